"""RoboNet Hub: upload throughput with checks, browse latency at 10k trajectories, QC accuracy.

Run: python benchmarks/bench_hub.py [--uploads 40] [--indexed 10000] [--browse-requests 100]

(1) uploads/s: ``robonet hub serve --workers 2`` (SQLite, local files) in a subprocess, fed
    distinct synthetic files (96x128, 31 steps, one camera) by ``upload_dir`` with 4 files in
    flight; every upload is fully checked, stored and catalogued before its answer.
(2) browse latency: a second hub whose collection holds ``--indexed`` accepted files (small
    synthetic trajectories placed in storage and indexed, then catalogued by the library's
    ``Catalog.build``), timing the browse page unfiltered, filtered by robot, and filtered by
    robot + lab; p50/p95 over all requests. Then 20 more uploads to that hub (in-process
    server): the rate once every accepted file updates a large catalog.
(3) QC accuracy: detection rate = planted-defect files (every defect of
    ``robonet.hub.defects`` x 10 seeds) whose intended check failed; false-rejection rate =
    clean files rejected, over the 6 real samples, 50 synthetic and 20 MuJoCo-simulated files.
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import h5py
import httpx
from common import SAMPLES, markdown_table, write_results

from robonet.catalog.catalog import Catalog
from robonet.hub import db
from robonet.hub.checks import check_bytes, check_file
from robonet.hub.client import UploadConfig, upload_dir
from robonet.hub.defects import DEFECTS, planted
from robonet.hub.server import free_port, running, wait_ready
from robonet.hub.service import HubConfig
from robonet.hub.storage import COLLECTION, Storage
from robonet.synthetic import SyntheticConfig, write_dataset


def bench_uploads(tmp: Path, n: int) -> dict:
    files = tmp / "to_upload"
    write_dataset(files, n, seed=1000, progress=False)
    data, port = tmp / "hub_uploads", free_port()
    token = db.add_user(db.connect(HubConfig(data).db_url), "bench")
    server = subprocess.Popen([sys.executable, "-m", "robonet.cli", "hub", "serve", "--hub-dir", str(data),
                               "--port", str(port), "--workers", "2", "--log-level", "warning"])
    try:
        url = f"http://127.0.0.1:{port}"
        wait_ready(url, timeout_s=60)
        start = time.perf_counter()
        results = upload_dir(files, UploadConfig(url, token, workers=4), progress=False)
        elapsed = time.perf_counter() - start
    finally:
        server.terminate()
        server.wait(30)
    statuses = [r["status"] for r in results]
    return {"files": n, "seconds": round(elapsed, 2), "uploads_per_s": round(n / elapsed, 2),
            "accepted": statuses.count("accepted"), "server_workers": 2, "client_in_flight": 4}


def populate(data: Path, n: int) -> HubConfig:
    """A hub whose collection and index hold ``n`` distinct accepted trajectories."""
    config = HubConfig(data)
    bases = write_dataset(data / "bases", 50, progress=False, config=SyntheticConfig(T=8, height=48, width=64))
    storage = Storage(config.storage_url)
    rows = []
    now = datetime.now(UTC)
    for i in range(n):
        tmp = data / "one.hdf5"
        shutil.copyfile(bases[i % len(bases)], tmp)
        with h5py.File(tmp, "r+") as h5:  # distinct content, and a lab to filter by
            h5["metadata"].attrs["background"] = f"lab{i % 20}"
            h5["metadata"].attrs["term_t"] = i
        sha = hashlib.sha256(tmp.read_bytes()).hexdigest()
        key = Storage.key(COLLECTION, sha)
        target = Path(config.storage_url) / key
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp.replace(target)
        rows.append({"sha256": sha, "name": f"traj{i}.hdf5", "key": key, "status": db.ACCEPTED,
                     "size": target.stat().st_size, "report": {"failed": []}, "created": now})
    shutil.rmtree(data / "bases")
    sessions = db.connect(config.db_url)
    with sessions.begin() as session:
        session.execute(db.Upload.__table__.insert(), rows)
    Catalog.build(storage.area_url(COLLECTION), workers=2, progress=False)
    return config


def bench_browse(tmp: Path, n: int, requests: int) -> dict:
    started = time.perf_counter()
    config = populate(tmp / "hub_browse", n)
    setup_s = time.perf_counter() - started
    queries = {"all": {}, "robot": {"robot": "sawyer"}, "robot+lab": {"robot": "kuka", "background": "lab3"}}
    latencies: dict[str, list[float]] = {name: [] for name in queries}
    with running(config) as url, httpx.Client() as client:
        for params in queries.values():  # warm: the first request loads the catalog
            client.get(f"{url}/", params=params).raise_for_status()
        for _ in range(requests):
            for name, params in queries.items():
                start = time.perf_counter()
                response = client.get(f"{url}/", params=params)
                latencies[name].append((time.perf_counter() - start) * 1000)
                response.raise_for_status()
        shown = client.get(f"{url}/api/trajectories", params={"robot": "sawyer"}).json()["matched"]
        # Each accepted upload updates the catalog of the whole collection before answering.
        late = write_dataset(tmp / "late", 20, seed=20_000, progress=False)
        token = db.add_user(db.connect(config.db_url), "late")
        start = time.perf_counter()
        upload_dir(tmp / "late", UploadConfig(url, token, workers=4), progress=False)
        late_rate = len(late) / (time.perf_counter() - start)
    every = sorted(v for values in latencies.values() for v in values)
    return {"indexed": n, "setup_s": round(setup_s, 1), "requests": len(every), "sawyer_matched": shown,
            "uploads_per_s_when_indexed": round(late_rate, 2),
            "p50_ms": round(statistics.median(every), 1), "p95_ms": round(every[int(0.95 * (len(every) - 1))], 1),
            "per_query_p95_ms": {k: round(sorted(v)[int(0.95 * (len(v) - 1))], 1) for k, v in latencies.items()}}


def bench_qc(tmp: Path, seeds: int = 10) -> dict:
    detected, per_defect = 0, {}
    for defect, check in DEFECTS.items():
        hits = sum(check in check_bytes(planted(defect, seed), defect).failed for seed in range(seeds))
        per_defect[defect] = hits / seeds
        detected += hits
    clean: dict[str, list[str]] = {"real": [str(p) for p in sorted(SAMPLES.glob("*.hdf5"))]}
    clean["synthetic"] = [str(p) for p in write_dataset(tmp / "clean_synthetic", 50, seed=5000, progress=False)]
    try:
        from robonet.sim import collect_dataset

        clean["simulated"] = collect_dataset(tmp / "clean_sim", robots=("sawyer", "panda", "kuka", "widowx", "ur5e"),
                                             n_per_robot=4, image_size=(96, 128))
    except ImportError as exc:  # the sim extra is not installed
        print(f"simulated files skipped: {exc}", file=sys.stderr)
    rejected = {name: [Path(p).name for p in paths if not check_file(p).passed] for name, paths in clean.items()}
    n_clean = sum(len(paths) for paths in clean.values())
    n_planted = len(DEFECTS) * seeds
    return {"planted": n_planted, "detected": detected, "qc_detection_rate": round(detected / n_planted, 4),
            "per_defect_detection": per_defect, "clean": {k: len(v) for k, v in clean.items()},
            "rejected": rejected,
            "qc_false_rejection_rate": round(sum(len(v) for v in rejected.values()) / n_clean, 4)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--uploads", type=int, default=40)
    parser.add_argument("--indexed", type=int, default=10_000)
    parser.add_argument("--browse-requests", type=int, default=100, help="requests per query")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-hub-") as tmp_dir:
        tmp = Path(tmp_dir)
        qc = bench_qc(tmp)
        print("qc", qc, flush=True)
        uploads = bench_uploads(tmp, args.uploads)
        print("uploads", uploads, flush=True)
        browse = bench_browse(tmp, args.indexed, args.browse_requests)
        print("browse", browse, flush=True)
    summary = {"uploads_per_s": uploads["uploads_per_s"], "browse_p50_ms": browse["p50_ms"],
               "browse_p95_ms": browse["p95_ms"], "qc_detection_rate": qc["qc_detection_rate"],
               "qc_false_rejection_rate": qc["qc_false_rejection_rate"]}
    table = markdown_table(["measure", "value", "goal"], [
        ["uploads/s with checks (2 server workers)", uploads["uploads_per_s"], ""],
        [f"uploads/s with {browse['indexed']} indexed (1 server process)", browse["uploads_per_s_when_indexed"], ""],
        [f"browse p50 ms ({browse['indexed']} indexed)", browse["p50_ms"], ""],
        [f"browse p95 ms ({browse['indexed']} indexed)", browse["p95_ms"], "< 200"],
        [f"QC detection rate ({qc['planted']} planted defects)", qc["qc_detection_rate"], ">= 0.95"],
        [f"QC false-rejection rate ({sum(qc['clean'].values())} clean files)", qc["qc_false_rejection_rate"],
         "<= 0.05"],
    ])
    out = write_results("hub", summary, {"uploads": uploads, "browse": browse, "qc": qc}, table)
    print(table)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
