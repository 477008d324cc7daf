"""Fresh-point soundness probe of the load-aware cellular bound (issue 15, docs/model.md).

Points the grid does not hold, drawn with numpy seed 20261218: 30 of the paper's protocol
(n uniform in [2, 60], rho log-uniform in [0.02, 0.97], every other one with the Poisson
collision form, which load-aware contention refuses since the second session of 2026-12-18)
and 8 of other protocols (W, m, M, t_s, t_c drawn). Each is simulated with every station
Poisson (`simulate`, seed 7000 + index; 10^6 packets, 2*10^6 where n >= 30 and rho >= 0.8)
and compared with the bound at every 50th order statistic with >= 100 samples beyond it and an
empirical tail >= 1e-4 (the criterion of issue 15). Points whose model loss exceeds 0.9 are
reported, not simulated.

    PYTHONPATH=python python3 examples/probe_load_aware.py [INDEX ...]   # about 12 minutes

One JSON line per point: min_ratio = smallest eps(d)/P_hat(D > d) (< 1: the simulation beats
the bound), tight_E = delay_bound(E) / simulated E-quantile.
"""

from __future__ import annotations

import json
import sys

import numpy as np

import safegap


def points() -> list[dict]:
    rng = np.random.default_rng(20261218)
    pts = []
    for i in range(30):
        n = int(rng.integers(2, 61))
        rho = float(np.exp(rng.uniform(np.log(0.02), np.log(0.97))))
        pts.append({"n": n, "rho": rho, "kw": {"collision_model": "poisson" if i % 2 else "exact"}})
    for _ in range(8):
        n = int(rng.integers(3, 31))
        rho = float(rng.uniform(0.05, 0.9))
        last = int(rng.choice([3, 7]))
        kw = {
            "cw_min": int(rng.choice([2, 8, 16])),
            "last_stage": last,
            "max_doublings": int(rng.integers(1, last + 1)),
            "success_slots": float(rng.choice([5, 20])),
            "collision_slots": float(rng.choice([2, 10])),
            "collision_model": str(rng.choice(["exact", "poisson"])),
        }
        pts.append({"n": n, "rho": rho, "kw": kw})
    return pts


def probe(idx: int, p: dict) -> dict:
    r: dict = {"idx": idx, "n": p["n"], "rho": p["rho"], **p["kw"]}
    try:
        base = safegap.CellularV2V(n_vehicles=p["n"], arrival_rate=1.0, **p["kw"])
    except safegap.InvalidParameterError as err:
        return {**r, "refused": str(err)}
    m = base.with_utilisation(p["rho"])
    r.update(arrival_rate=m.arrival_rate, loss=m.loss_probability)
    if m.loss_probability > 0.9:
        return {**r, "skipped": "loss > 0.9"}
    k = 2_000_000 if p["n"] >= 30 and p["rho"] >= 0.8 else 1_000_000
    x = np.sort(m.simulate(packets=k, seed=7000 + idx))
    d = np.unique(x[k - np.arange(100, k, 50)])
    beyond = k - np.searchsorted(x, d, side="right")
    keep = (beyond >= 100) & (beyond / k >= 1e-4)
    ratio = np.asarray(m.violation_probability(d[keep])) / (beyond[keep] / k)
    j = int(np.argmin(ratio))
    r.update(packets=k, min_ratio=float(ratio[j]), at_d=float(d[keep][j]))
    for e in (1e-2, 1e-3, 1e-4):
        r[f"tight_{e:g}"] = float(m.delay_bound(e)) / float(np.quantile(x, 1 - e))
    return r


def main() -> None:
    only = {int(a) for a in sys.argv[1:]}
    for idx, p in enumerate(points()):
        if not only or idx in only:
            print(json.dumps(probe(idx, p)), flush=True)


if __name__ == "__main__":
    main()
