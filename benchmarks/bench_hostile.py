"""Hostile files against the reader and a live hub: named errors, peak memory, no 5xx.

Run: python benchmarks/bench_hostile.py

Every attack of ``robonet.hub.hostile`` spoils each of the six real samples (so 12 x 6
files, each under 1 MB). For each file, in a fresh process: ``robonet.read`` and the hub's
checks; a "read" attack must raise a FormatError naming the file and the problem, a "qc"
attack must fail a check whose detail names it. Peak memory is that process's maximum RSS
(imports included) and, beside it, the rise above the same process's baseline after one
honest read and check. Then a live hub (in-process uvicorn, SQLite) receives every file, and
its pages and API are fetched (browse, listing, upload page, health, each upload's page and
JSON), once as it runs and once after a restart with recovery: every 5xx is counted.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import httpx
from common import SAMPLES, markdown_table, write_results

from robonet.hub import db
from robonet.hub.hostile import ATTACKS, hostile_bytes
from robonet.hub.server import running
from robonet.hub.service import HubConfig

_PROBE = """
import io, json, resource, sys
import robonet
from robonet.hub.checks import check_file

def peak():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

honest, path, stopped_by, problem = sys.argv[1:]
robonet.read(honest)
check_file(honest)
base = peak()
outcome = {"read": "ok", "read_error": ""}
try:
    robonet.read(path)
except robonet.FormatError as exc:
    outcome["read"], outcome["read_error"] = "FormatError", str(exc)
except Exception as exc:  # what the benchmark is looking for
    outcome["read"], outcome["read_error"] = type(exc).__name__, str(exc)
report = check_file(path)
details = " ".join(c.detail for c in report.checks if c.verdict == "fail")
named = (outcome["read"] == "FormatError" and path in outcome["read_error"] and problem in outcome["read_error"]
         if stopped_by == "read" else not report.passed and problem in details)
print(json.dumps({**outcome, "qc_failed": report.failed, "named": named, "baseline_mb": base, "peak_mb": peak()}))
"""


def probe(honest: Path, path: Path, attack: str) -> dict:
    a = ATTACKS[attack]
    out = subprocess.run([sys.executable, "-c", _PROBE, str(honest), str(path), a.stopped_by, a.problem],
                         capture_output=True, text=True, timeout=300)
    if out.returncode != 0:
        return {"named": False, "crashed": out.stderr.strip().splitlines()[-1:], "peak_mb": float("nan"),
                "baseline_mb": float("nan")}
    return json.loads(out.stdout.strip().splitlines()[-1])


def hub_pass(url: str, shas: list[str], token: str) -> list[str]:
    """Every page and API answer a visitor (and the contributor) can ask for; the 5xx among them."""
    paths = ["/", "/api/trajectories", "/upload", "/api/health", "/download"]
    paths += [p for sha in shas for p in (f"/trajectories/{sha}", f"/api/trajectories/{sha}")]
    bad = []
    for auth in ({}, {"Authorization": f"Bearer {token}"}):
        for path in paths:
            status = httpx.get(url + path, headers=auth, timeout=120).status_code
            if status >= 500:
                bad.append(f"{status} {path}")
    return bad


def main() -> None:
    samples = sorted(SAMPLES.glob("*.hdf5"))
    rows, detail = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = []
        for sample in samples:
            for attack in ATTACKS:
                path = folder / f"{attack}--{sample.stem}.hdf5"
                path.write_bytes(hostile_bytes(attack, sample.read_bytes()))
                files.append((attack, sample, path))
        for attack, sample, path in files:
            result = probe(sample, path, attack)
            result["size_kb"] = path.stat().st_size / 1024
            detail[path.name] = result

        config = HubConfig(folder / "hub")
        token = db.add_user(db.connect(config.db_url), "attacker")
        fivexx, shas = [], []
        with running(config) as url:
            for _, _, path in files:
                response = httpx.post(f"{url}/api/trajectories", content=path.read_bytes(), timeout=300,
                                      headers={"Authorization": f"Bearer {token}", "X-Filename": path.name})
                if response.status_code >= 500:
                    fivexx.append(f"{response.status_code} upload {path.name}")
                else:
                    body = response.json()
                    shas.append(body["sha256"])
                    detail[path.name]["hub_status"] = body["status"]
            fivexx += hub_pass(url, shas, token)
        with running(config) as url:  # a restart: recovery over everything it received
            fivexx += [f"after restart: {b}" for b in hub_pass(url, shas, token)]

    per_attack = {}
    for attack, a in ATTACKS.items():
        results = [r for name, r in detail.items() if name.startswith(f"{attack}--")]
        per_attack[attack] = results
        rows.append([attack, a.stopped_by, f"{sum(r['named'] for r in results)}/{len(results)}",
                     f"{max(r['size_kb'] for r in results):.0f}",
                     f"{max(r['peak_mb'] for r in results):.0f}",
                     f"{max(r['peak_mb'] - r['baseline_mb'] for r in results):.0f}",
                     ", ".join(sorted({r.get('hub_status', '?') for r in results}))])
    worst = max(detail.values(), key=lambda r: r["peak_mb"])
    summary = {
        "hostile_files_tried": len(detail),
        "hostile_named_errors": sum(r["named"] for r in detail.values()) / len(detail),
        "peak_rss_mb_worst_file": round(worst["peak_mb"], 1),
        "peak_rss_rise_mb_worst_file": round(max(r["peak_mb"] - r["baseline_mb"] for r in detail.values()), 1),
        "largest_file_kb": round(max(r["size_kb"] for r in detail.values()), 1),
        "hub_5xx_after_hostile_uploads": len(fivexx),
        "hub_accepted_hostile_files": sum(r.get("hub_status") == "accepted" for r in detail.values()),
    }
    table = markdown_table(["attack", "stopped by", "named errors", "largest file KB", "peak RSS MB",
                            "rise over baseline MB", "hub verdicts"], rows)
    print(table)
    print(json.dumps(summary, indent=2))
    if fivexx:
        print("5xx:", *fivexx, sep="\n  ")
    notes = ("Peak RSS is the probing process's maximum resident memory, imports (h5py, PyAV, numpy) "
             "included; the rise is above its own baseline after one honest read and check of the same "
             "sample. Each attack spoils each of the six real samples.")
    write_results("hostile", summary, {"files": detail, "fivexx": fivexx}, table, notes)


if __name__ == "__main__":
    main()
