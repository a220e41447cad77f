"""The built wheel works on its own: installed in a fresh venv (not the editable checkout),
its console command, the hub (migrations shipped as package data), the reader and the
shipped model all run from it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import httpx
import pytest

from robonet.hub.server import free_port, wait_ready

ROOT = Path(__file__).resolve().parents[1]
_NOT_SOURCE = shutil.ignore_patterns(".venv", ".git", "build", "dist", "*.egg-info", "__pycache__", "runs",
                                     "demo_out", "benchmarks", "docs", "tests")


@pytest.mark.slow
def test_the_wheel_installs_and_runs_without_the_checkout(tmp_path: Path, samples: list[Path]) -> None:
    source = tmp_path / "source"
    shutil.copytree(ROOT, source, ignore=_NOT_SOURCE)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp_path / "dist"), str(source)], check=True, capture_output=True)
    [wheel] = (tmp_path / "dist").glob("robonet-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for needed in ("robonet/hub/migrations/env.py", "robonet/hub/migrations/versions/0001_initial.py",
                   "robonet/hub/migrations/versions/0002_admins.py", "robonet/models/weights/push-base.pt",
                   "robonet/models/weights/push-object.pt", "robonet/models/weights/push-object-ensemble.pt",
                   "robonet/models/weights/push-hybrid.pt"):
        assert needed in names, needed

    # A fresh venv holding the wheel. Its dependencies come from this environment through a
    # .pth line (nothing to download); .pth files are not processed in a directory added that
    # way, so the editable install of the checkout stays out of it.
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, capture_output=True)
    python = venv / "bin" / "python"
    purelib = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             check=True, capture_output=True, text=True).stdout.strip()
    Path(purelib, "robonet-test-deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([str(python), "-m", "pip", "install", "--no-deps", "--no-index", "-q", str(wheel)],
                   check=True, capture_output=True)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    robonet = [str(venv / "bin" / "robonet")]

    def run(*args: str) -> str:
        out = subprocess.run(list(args), capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
        assert out.returncode == 0, out.stderr
        return out.stdout

    where = run(str(python), "-c", "import robonet; print(robonet.__file__)")
    assert where.strip().startswith(purelib), where
    assert "serve" in run(*robonet, "hub", "--help")
    script = ("import sys, robonet\n"
              "from robonet.models import pretrained\n"
              "t = robonet.read(sys.argv[1])\n"
              "model = pretrained('push-base')\n"
              "print(t.images[0].shape, type(model).__name__)\n")
    assert "VideoPredictor" in run(str(python), "-c", script, str(samples[0]))

    port = free_port()
    server = subprocess.Popen([*robonet, "hub", "serve", "--hub-dir", str(tmp_path / "hub"), "--port", str(port),
                               "--log-level", "warning"], env=env, cwd=tmp_path)
    try:
        wait_ready(f"http://127.0.0.1:{port}", timeout_s=60)
        assert httpx.get(f"http://127.0.0.1:{port}/api/health").json()["ok"] is True
    finally:
        server.terminate()
        server.wait(timeout=30)


def test_no_source_file_is_hidden_by_gitignore() -> None:
    """A pattern in .gitignore once matched src/robonet/data/ and a new module never reached
    CI: every file under the source, test, benchmark and docs folders is one git would add."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    folders = ["src", "tests", "benchmarks", "docs", "Makefile", "pyproject.toml", "README.md"]

    def git_ls(*flags: str) -> list[str]:
        return subprocess.run(["git", "ls-files", *flags, "--ignored", "--exclude-standard", "--", *folders],
                              cwd=ROOT, check=True, capture_output=True, text=True).stdout.split()

    # Untracked files a pattern hides, and tracked ones it matches: the same pattern would
    # hide their next sibling.
    listed = git_ls("--others") + git_ls("--cached")
    generated = ("__pycache__/", ".pyc", ".egg-info/")
    hidden = [p for p in listed if not any(g in p or p.endswith(g) for g in generated)]
    assert not hidden, f"matched by .gitignore (a new file there is never committed): {hidden}"
