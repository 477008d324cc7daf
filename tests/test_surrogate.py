"""The neural surrogate through Python: shipped models, batch API, model-file errors, the
out-of-domain policies, IDC with bound="surrogate" and the train-surrogate command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import safegap
from safegap import Idc, InvalidParameterError, ModelFileError, Surrogate, UnstableError
from safegap.cli import main

KINDS = ["cellular", "mmwave", "hybrid"]


def _sample(s: Surrogate, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    d = s.domain
    out = {
        "epsilon": np.exp(rng.uniform(*np.log(d["epsilon"]), n)),
        "arrival_rate": np.exp(rng.uniform(*np.log(d["arrival_rate"]), n)),
        "n_vehicles": rng.integers(d["n_vehicles"][0], d["n_vehicles"][1] + 1, n).astype(float),
    }
    if "snr_db" in d:
        out["snr_db"] = rng.uniform(*d["snr_db"], n)
    if "mmwave_share" in d:
        out["mmwave_share"] = rng.uniform(*d["mmwave_share"], n)
    return out


@pytest.mark.parametrize("kind", KINDS)
def test_shipped_model_is_conservative_on_fresh_points(kind: str) -> None:
    s = Surrogate.default(kind)
    assert s.kind == kind
    assert s.provenance["command"].startswith("safegap train-surrogate")
    pts = _sample(s, 400, np.random.default_rng(20261216))
    batch = s.delay_bound_batch(kind=kind, **pts)
    assert batch.shape == (400,)
    for i in range(400):
        q = {k: float(v[i]) for k, v in pts.items()}
        q["n_vehicles"] = int(q["n_vehicles"])
        exact = s.exact_delay_bound(kind=kind, **q)  # type: ignore[arg-type]
        single = s.delay_bound(kind=kind, **q)  # type: ignore[arg-type]
        assert single == batch[i]
        assert single >= exact, (kind, q, single, exact)


def test_batch_broadcasts_and_keeps_shape() -> None:
    s = Surrogate.default("mmwave")
    eps = np.array([[1e-3], [1e-2]])
    out = s.delay_bound_batch(
        kind="mmwave",
        epsilon=eps,
        arrival_rate=s.domain["arrival_rate"][1] / 2,
        n_vehicles=np.array([4.0, 8.0, 12.0]),
        snr_db=15.0,
    )
    assert out.shape == (2, 3)
    assert np.all(out[0] >= out[1])  # a smaller ε needs a longer bound
    with pytest.raises(InvalidParameterError, match="n_vehicles"):
        s.delay_bound_batch(
            kind="mmwave", epsilon=1e-3, arrival_rate=1.0, n_vehicles=2.5, snr_db=1.0
        )


def test_out_of_domain_falls_back_or_raises() -> None:
    s = Surrogate.default("cellular")
    q = {
        "kind": "cellular",
        "epsilon": 1e-3,
        "n_vehicles": 6,
        "arrival_rate": s.domain["arrival_rate"][0] / 10,
    }
    assert s.delay_bound(**q) == s.exact_delay_bound(**q)  # type: ignore[arg-type]
    strict = Surrogate.default("cellular", on_out_of_domain="raise")
    with pytest.raises(InvalidParameterError) as info:
        strict.delay_bound(**q)  # type: ignore[arg-type]
    assert info.value.parameter == "arrival_rate"
    unstable = {**q, "arrival_rate": 1e4}
    with pytest.raises(UnstableError):
        s.delay_bound(**unstable)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="kind"):
        s.delay_bound(**{**q, "kind": "mmwave"})  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="snr_db"):
        Surrogate.default("hybrid").delay_bound(
            kind="hybrid", epsilon=1e-3, arrival_rate=1.0, n_vehicles=4
        )
    with pytest.raises(InvalidParameterError, match="on_out_of_domain"):
        Surrogate.default("cellular", on_out_of_domain="guess")
    # A value the kind does not use is still checked, never silently taken.
    for bad in ({"snr_db": float("nan")}, {"mmwave_share": 2.0}):
        with pytest.raises(InvalidParameterError) as info:
            s.delay_bound(**{**q, **bad})  # type: ignore[arg-type]
        assert info.value.parameter == next(iter(bad))


def test_save_load_round_trip(tmp_path: Path) -> None:
    s = Surrogate.default("hybrid")
    path = tmp_path / "h.json"
    s.save(str(path))
    again = Surrogate.load(str(path))
    pts = _sample(s, 100, np.random.default_rng(1))
    np.testing.assert_array_equal(
        s.delay_bound_batch(kind="hybrid", **pts), again.delay_bound_batch(kind="hybrid", **pts)
    )
    assert again.domain == s.domain
    assert again.calibration_margin == s.calibration_margin


def test_bad_model_files_raise_model_file_error(tmp_path: Path) -> None:
    good = (Path(safegap.__file__).parent / "data" / "surrogate_cellular.json").read_text()
    truncated = tmp_path / "t.json"
    truncated.write_text(good[: len(good) // 2])
    corrupt = tmp_path / "c.json"
    corrupt.write_text("{not json")
    doc = json.loads(good)
    doc["version"] = 999
    old = tmp_path / "v.json"
    old.write_text(json.dumps(doc))
    doc = json.loads(good)
    doc["kind"] = "predictor"
    wrong_kind = tmp_path / "k.json"
    wrong_kind.write_text(json.dumps(doc))
    for path in (truncated, corrupt, old, wrong_kind, tmp_path / "missing.json"):
        with pytest.raises(ModelFileError):
            Surrogate.load(str(path))


@pytest.mark.parametrize("network", KINDS)
def test_idc_uses_the_surrogate_by_default(network: str) -> None:
    n, length = 4, 4.5
    positions = -np.arange(n) * (length + 25.0)
    args = (positions.astype(float), np.full(n, 15.0), np.zeros(n), np.full(n, length))
    cond = {"snr_db": 20.0, "arrival_rate": 2.0, "n_vehicles": 6}
    sur = Idc(network=network).step(*args, time_s=0.0, dt_s=0.1, **cond)
    exact = Idc(bound="exact", network=network).step(*args, time_s=0.0, dt_s=0.1, **cond)
    assert np.all(sur.delay_bound[1:] >= exact.delay_bound[1:])
    assert np.all(sur.delay_bound[1:] <= exact.delay_bound[1:] * 1.15)
    # A template the shipped surrogates do not model: "surrogate" refuses it, the default
    # ("auto") plans with the template's exact bound.
    custom = safegap.CellularV2V(n_vehicles=10, arrival_rate=1.0, success_slots=15.0)
    with pytest.raises(InvalidParameterError, match="network"):
        Idc(network=custom, bound="surrogate")
    if network == "cellular":
        auto = Idc(network=custom).step(*args, time_s=0.0, dt_s=0.1, **cond)
        own = Idc(network=custom, bound="exact").step(*args, time_s=0.0, dt_s=0.1, **cond)
        np.testing.assert_array_equal(auto.delay_bound, own.delay_bound)
        assert np.all(own.delay_bound[1:] > exact.delay_bound[1:])


def test_train_surrogate_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cell.json"
    assert (
        main(
            [
                "train-surrogate",
                "--kind",
                "cellular",
                "--out",
                str(out),
                "--points",
                "200",
                "--seed",
                "3",
            ]
        )
        == 0
    )
    table = capsys.readouterr().out
    assert "underestimates, test" in table
    s = Surrogate.load(str(out))
    assert s.provenance["seed"] == 3
    assert "--points 200" in s.provenance["command"]
    assert s.metrics["overestimate_max_calibration"] >= 0.0


def test_train_surrogate_defaults_to_the_shipped_files_points() -> None:
    """Without --points the command trains with the points each shipped file records."""
    from safegap.cli.train_surrogate import SHIPPED_POINTS

    for kind, points in SHIPPED_POINTS.items():
        command = Surrogate.default(kind).provenance["command"].split()
        assert int(command[command.index("--points") + 1]) == points, kind
