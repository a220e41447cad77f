"""The hub's HTML pages (Jinja2, autoescaped), kept in code so an installed wheel has them."""

from __future__ import annotations

from jinja2 import DictLoader, Environment, select_autoescape

_BASE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{% block title %}RoboNet Hub{% endblock %}</title>
<style>
body { font-family: system-ui, sans-serif; margin: 1.5em; max-width: 72em; }
nav a { margin-right: 1em; } table { border-collapse: collapse; }
td, th { border-bottom: 1px solid #ddd; padding: .25em .6em; text-align: left; font-size: .92em; }
.pass { color: #17702a; } .fail { color: #b00020; font-weight: bold; } .skip { color: #777; }
.accepted { color: #17702a; } .quarantined { color: #b00020; }
form.filters label { margin-right: .8em; } video { width: 320px; margin: .3em; background: #000; }
</style></head><body>
<nav><a href="/">Browse</a><a href="/upload">Upload</a></nav>
{% block body %}{% endblock %}
</body></html>"""

_REPORT = """{% macro report_table(report) %}
<table class="report"><tr><th>check</th><th>verdict</th><th>value</th><th>threshold</th><th>detail</th></tr>
{% for c in report.checks %}<tr data-check="{{ c.name }}"><td>{{ c.name }}</td>
<td class="{{ c.verdict }}">{{ c.verdict }}</td><td>{{ c.value }}</td><td>{{ c.threshold }}</td>
<td>{{ c.detail }}</td></tr>{% endfor %}</table>
{% endmacro %}"""

_BROWSE = """{% extends "base.html" %}{% block body %}
<h1>RoboNet Hub</h1>
<p id="counts">{{ total }} trajectories in the collection{% for status, n in counts.items() %},
{{ n }} {{ status }}{% endfor %}. Showing {{ shown }} of {{ matched }} matching.</p>
<form class="filters" method="get" action="/">
{% for name, values in facets.items() %}<label>{{ name }}
<select name="{{ name }}"><option value="">any</option>
{% for value, n in values %}<option value="{{ value }}"{% if filters.get(name) == value %} selected{% endif %}>
{{ value }} ({{ n }})</option>{% endfor %}</select></label>{% endfor %}
<button type="submit">Filter</button> <a href="/download?{{ query }}" id="download">Download these ({{ matched }})</a>
</form>
<table id="trajectories"><tr><th>trajectory</th><th>robot</th><th>gripper</th><th>cameras</th>
<th>background</th><th>objects</th><th>T</th><th>frames</th></tr>
{% for r in rows %}<tr><td><a class="traj" href="/trajectories/{{ r.sha256 }}">{{ r.sha256[:12] }}</a></td>
<td class="robot">{{ r.robot }}</td><td>{{ r.gripper }}</td><td>{{ r.camera_configuration }} ({{ r.ncam }})</td>
<td>{{ r.background }}</td><td>{{ r.object_classes | join(", ") }}</td><td>{{ r.T }}</td>
<td>{{ r.frame_dim | join("x") if r.frame_dim }}</td></tr>{% endfor %}</table>
{% if next_start is not none %}<p><a href="/?{{ query }}&start={{ next_start }}">next page</a></p>{% endif %}
{% endblock %}"""

_TRAJECTORY = """{% extends "base.html" %}{% from "report.html" import report_table %}
{% block title %}{{ upload.name }} - RoboNet Hub{% endblock %}{% block body %}
<h1>{{ upload.name }}</h1>
<p>sha256 <code>{{ upload.sha256 }}</code>, <span class="{{ upload.status }}">{{ upload.status }}</span>,
{{ upload.size }} bytes, from {{ contributor }}, {{ upload.created }}.
<a href="/api/trajectories/{{ upload.sha256 }}/file">download HDF5</a></p>
{% if error %}<p class="fail">{{ error }}</p>{% endif %}
<div id="videos">{% for cam in cams %}
<video id="cam{{ cam }}" src="/trajectories/{{ upload.sha256 }}/cam{{ cam }}.mp4" controls muted autoplay loop
 playsinline></video>{% endfor %}</div>
<div id="plots">{{ actions_svg | safe }} {{ states_svg | safe }}</div>
<h2>Metadata</h2><table id="metadata">{% for k, v in metadata.items() %}
<tr><th>{{ k }}</th><td>{{ v }}</td></tr>{% endfor %}</table>
{% if metadata_hidden %}<p id="metadata-hidden">{{ metadata_hidden }} more attributes not shown</p>{% endif %}
<h2>Quality checks</h2>{{ report_table(upload.report) }}
{% endblock %}"""

_UPLOAD = """{% extends "base.html" %}{% from "report.html" import report_table %}
{% block title %}Upload - RoboNet Hub{% endblock %}{% block body %}
<h1>Upload trajectories</h1>
<form id="upload" method="post" action="/upload" enctype="multipart/form-data">
<label>Contributor token <input type="password" name="token" required></label>
<input type="file" name="file" accept=".hdf5,.h5" multiple required>
<button type="submit">Upload</button></form>
{% if error %}<p class="fail" id="error">{{ error }}</p>{% endif %}
{% for r in results %}<div class="result"><h3><a href="{{ r.url }}">{{ r.name }}</a>:
<span class="status {{ r.status }}">{{ r.status }}</span>{% if r.existing %} (already {{ r.existing }}){% endif %}</h3>
{% if r.report %}{{ report_table(r.report) }}{% endif %}</div>{% endfor %}
<h2>Recent uploads</h2><table id="recent"><tr><th>file</th><th>status</th><th>failed checks</th><th>from</th></tr>
{% for u in recent %}<tr><td><a href="/trajectories/{{ u.sha256 }}">{{ u.name }}</a></td>
<td class="{{ u.status }}">{{ u.status }}</td><td>{{ u.report.failed | join(", ") }}</td>
<td>{{ u.user.name if u.user else "(recovered)" }}</td></tr>{% endfor %}</table>
{% endblock %}"""

ENV = Environment(
    loader=DictLoader({"base.html": _BASE, "report.html": _REPORT, "browse.html": _BROWSE,
                       "trajectory.html": _TRAJECTORY, "upload.html": _UPLOAD}),
    autoescape=select_autoescape(default=True, default_for_string=True),
)


def render(name: str, **context: object) -> str:
    return ENV.get_template(name).render(**context)
