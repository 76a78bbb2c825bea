"""A depot system's client: upload one recording to GearWatch and print the diagnosis.

    python examples/depot_client.py FILE.csv --rpm 4380 --torque-nm 100 --asset 401-3-1 \
        [--url http://127.0.0.1:8000] [--key KEY]   (or env GEARWATCH_API_KEY)

The key needs role ``ingest`` (``gearwatch apikey create --role ingest``). Exit 0 on success,
2 when the service refuses the file (its reason is printed), 1 when it cannot be reached.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import httpx


def upload(url: str, key: str, path: Path, **form: str) -> httpx.Response:
    with path.open("rb") as fh, httpx.Client(base_url=url, timeout=120) as client:
        return client.post("/api/v1/recordings", headers={"X-API-Key": key},
                           files={"file": (path.name, fh)},
                           data={k: v for k, v in form.items() if v is not None})


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", type=Path)
    ap.add_argument("--url", default=os.environ.get("GEARWATCH_URL", "http://127.0.0.1:8000"))
    ap.add_argument("--key", default=os.environ.get("GEARWATCH_API_KEY"))
    ap.add_argument("--rpm")
    ap.add_argument("--torque-nm")
    ap.add_argument("--fs")
    ap.add_argument("--asset")
    ap.add_argument("--units", default="m/s2")
    a = ap.parse_args()
    if not a.key:
        print("error: give --key or set GEARWATCH_API_KEY", file=sys.stderr)
        return 2
    try:
        r = upload(a.url, a.key, a.file, rpm=a.rpm, torque_nm=a.torque_nm, fs_hz=a.fs,
                   asset=a.asset, units=a.units)
    except (httpx.HTTPError, OSError) as exc:
        print(f"error: cannot upload to {a.url}: {exc}", file=sys.stderr)
        return 1
    if r.status_code not in (200, 201):
        detail = r.json().get("detail") if "json" in r.headers.get("content-type", "") else r.text
        print(f"error {r.status_code}: {detail}", file=sys.stderr)
        return 2 if r.status_code < 500 else 1
    rec = r.json()
    d = rec["diagnosis"]
    state = "stored" if r.status_code == 201 else "already stored"
    print(f"recording {rec['id']} ({state}) asset={rec['asset']} fs={rec['fs_hz']:g} Hz")
    wear = "n/a" if d["wear_mm"] is None else f"{d['wear_mm']:.3f} mm"
    print(f"condition: {d['condition']}  wear: {wear}  interval: {d.get('wear_interval_mm')}")
    print(f"motion: {d['motion']}  mesh: {d['mesh_hz']:.1f} Hz  model: {d['model_version']}")
    f = d["features"]
    print(json.dumps({k: f.get(k) for k in ("rms", "kurtosis", "peak_to_peak", "crest_factor",
                                            "sideband_index", "fm4", "na4")}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
