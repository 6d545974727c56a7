"""Batched sweep evaluation and the executors (issue 20): rows equal the per-point rows,
stability verdicts equal independent closed-loop eigenvalues, every executor gives the
same table, the CLI keeps its options, CSV columns and JSON keys."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamavc.analyses.sweep import run_sweep, sweep_from_dict
from beamavc.analyses.sweep.evaluate import evaluate_point, run_chunk, run_stability_chunk
from beamavc.analyses.sweep.executors import batch_order
from beamavc.cli import main
from beamavc.lti.plant import plant
from beamavc.models.lumped import LumpedBeam

OUTPUTS = ("stable", "growth_rate", "min_damping", "f1_closed_hz", "zeta1_closed")
#: stated tolerance of batched vs per-point rows (stacked numpy eigvals vs scipy eigvals
#: of one matrix: rounding of the eigenvalues only); measured max 3.9e-10 relative
RTOL = 1e-8


def _spec(n_elements=5):
    return sweep_from_dict({"model": {"n_elements": n_elements}, "sweep": {
        "study": "stability", "grid": {"controller.gain": [1.0]}}}).to_dict()


def _assert_rows_match(row, ref, overrides):
    assert row["status"] == "ok", (row["status"], overrides)
    scale = 2 * np.pi * max(ref["f1_closed_hz"], 1.0)          # |s| of the first mode
    ts = overrides.get("sampling.sample_time")
    if ts is not None:
        scale = max(scale, 1.0 / ts)
    assert row["growth_rate"] == pytest.approx(ref["growth_rate"], rel=RTOL,
                                               abs=1e-10 * scale), overrides
    if abs(ref["growth_rate"]) > 1e-8 * scale:                 # not marginal: same verdict
        assert row["stable"] is ref["stable"], overrides
    assert row["f1_closed_hz"] == pytest.approx(ref["f1_closed_hz"], rel=RTOL), overrides
    for k in ("min_damping", "zeta1_closed"):
        assert row[k] == pytest.approx(ref[k], rel=RTOL, abs=1e-10), (k, overrides)


point = st.fixed_dictionaries({
    "controller.gain": st.floats(0.0, 40.0),
    "controller.kp": st.sampled_from([0.0, 0.0, 20.0, 300.0]),
    "loop.actuator": st.integers(1, 5),
    "loop.sensor": st.integers(1, 5),
    "sampling": st.sampled_from([None, None, (1e-4, 0), (5e-4, 0), (2e-3, 0), (5e-4, 1),
                                 (1e-3, 2)]),
})


def _overrides(p):
    o = {"controller.gain": p["controller.gain"], "controller.kp": p["controller.kp"],
         "loop.actuator": p["loop.actuator"], "loop.sensor": p["loop.sensor"]}
    if p["sampling"] is not None:
        o["sampling.sample_time"], o["sampling.delay_samples"] = p["sampling"]
    return o


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(point, min_size=1, max_size=12))
def test_batched_rows_equal_per_point_rows_on_random_points(points):
    """A chunk of random points (several loops, continuous and sampled, PD, delays, every
    actuator/sensor pair) gives, point by point, the rows of evaluate_point."""
    spec = _spec()
    chunk = [(i, _overrides(p)) for i, p in enumerate(points)]
    rows = run_stability_chunk(spec, chunk)
    assert [r["point"] for r in rows] == list(range(len(points)))
    for row, (_, o) in zip(rows, chunk):
        for k, v in o.items():                                  # the overrides, unchanged
            assert row[k] == v
        try:
            ref = evaluate_point(spec, o)
        except ValueError as exc:
            assert row["status"] == str(exc).splitlines()[0]
            continue
        _assert_rows_match(row, ref, o)


def _reference_radius(gain: float, ts: float) -> float:
    """Independent: ZOH of the physical state space (eq. 25) by scipy, eig(Ad - g Bd C)."""
    from scipy.signal import cont2discrete

    P = plant(LumpedBeam(), 1, 5, "velocity", form="physical")
    Ad, Bd, Cd, _, _ = cont2discrete((P.A, P.B, P.C, P.D), ts, method="zoh")
    return float(np.max(np.abs(np.linalg.eigvals(Ad - gain * Bd @ Cd))))


@settings(max_examples=10, deadline=None)
@given(st.lists(st.tuples(st.floats(0.1, 30.0), st.floats(-4.0, -2.5)), min_size=2,
                max_size=8))
def test_sampled_verdicts_equal_closed_loop_eigenvalues(draws):
    """Sampled velocity feedback: 'stable' and the growth rate against the spectral radius
    of an independently discretised closed loop (scipy cont2discrete)."""
    spec = _spec()
    chunk = [(i, {"controller.gain": g, "sampling.sample_time": 10.0 ** e})
             for i, (g, e) in enumerate(draws)]
    for row, (_, o) in zip(run_chunk(spec, chunk), chunk):
        ts = o["sampling.sample_time"]
        rho = _reference_radius(o["controller.gain"], ts)
        assert row["growth_rate"] == pytest.approx(math.log(rho) / ts, rel=1e-7, abs=1e-7)
        if abs(rho - 1) > 1e-9:
            assert row["stable"] is bool(rho < 1), (o, rho)


def test_continuous_verdicts_across_the_critical_gain():
    """Paper, section 4: T_D = 7 stable, 9 unstable (actuator 1, tip velocity); every
    verdict against eig(A - T_D B C) of the physical state space."""
    sweep = sweep_from_dict({"model": {"n_elements": 5}, "sweep": {
        "study": "stability", "grid": {"controller.gain": {"start": 0.5, "stop": 12.0,
                                                           "num": 47}}}})
    res = run_sweep(sweep, workers=0)
    P = plant(LumpedBeam(), 1, 5, "velocity", form="physical")
    for r in res.rows:
        lam = np.linalg.eigvals(P.A - r["controller.gain"] * P.B @ P.C)
        assert r["stable"] is bool(lam.real.max() < 0)
        assert r["growth_rate"] == pytest.approx(lam.real.max(), rel=1e-7, abs=1e-9)
    verdict = {r["controller.gain"]: r["stable"] for r in res.rows}
    assert verdict[0.5] and not verdict[12.0]
    assert sum(verdict.values()) not in (0, len(verdict))


def test_bad_points_keep_the_per_point_status():
    """A bad gain, an inconsistent node and both: the status evaluate_point raises."""
    spec = _spec()
    chunk = [(0, {"controller.gain": -1.0, "loop.actuator": 9}),
             (1, {"controller.gain": 2.0, "loop.actuator": 9}),
             (2, {"controller.gain": -1.0, "loop.actuator": 1}),
             (3, {"controller.gain": 2.0, "loop.actuator": 1}),
             (4, {"loop.actuator": 9, "controller.gain": -1.0}),
             (5, {"controller.gain": -1.0, "loop.quantity": "speed"}),
             (6, {"controller.gain": 2.0, "loop.quantity": "speed"}),
             (7, {"loop.quantity": "speed", "controller.gain": -1.0})]
    rows = run_stability_chunk(spec, chunk)
    for row, (_, o) in zip(rows, chunk):
        try:
            evaluate_point(spec, o)
            expected = "ok"
        except ValueError as exc:
            expected = str(exc).splitlines()[0]
        assert row["status"] == expected
    assert "controller.gain" in rows[0]["status"] and "loop.actuator" in rows[1]["status"]
    assert rows[3]["status"] == "ok"
    assert "controller.gain" in rows[5]["status"] and "loop.quantity" in rows[6]["status"]
    assert "loop.quantity" in rows[7]["status"]


def test_consistency_check_does_not_read_the_gain():
    """The batched path validates the values shared by a batch once: that holds only
    while check_consistency ignores the value of controller.gain."""
    from beamavc.study import check_consistency

    class Recording(dict):
        read: set = set()

        def __getitem__(self, k):
            self.read.add(k)
            return super().__getitem__(k)

        def get(self, k, default=None):
            self.read.add(k)
            return super().get(k, default)

    values = Recording(_spec()["base"])
    values.update({"controller.gain": 3.0, "sampling.sample_time": 1e-3})
    check_consistency(values)
    assert values.read and "controller.gain" not in values.read


@settings(max_examples=20, deadline=None)
@given(st.lists(st.integers(0, 59), unique=True, min_size=1), st.booleans())
def test_points_and_batch_order(pending, gain_first):
    grid = {"controller.gain": [1.0, 2.0, 3.0], "loop.actuator": [1, 2],
            "sampling.sample_time": [1e-4, 1e-3]}
    if not gain_first:
        grid = dict(reversed(list(grid.items())))
    sweep = sweep_from_dict({"sweep": {"study": "stability", "grid": grid, "samples": 5,
                                       "random": {"beam.density": {"spread": 0.1}}}})
    assert sweep.points(pending) == [(i, sweep.point(i)) for i in pending]
    ordered = batch_order(sweep, pending)
    assert sorted(i for i, _ in ordered) == sorted(pending)
    assert all(o == sweep.point(i) for i, o in ordered)
    keys = [tuple((k, v) for k, v in o.items() if k != "controller.gain") for _, o in ordered]
    runs = [k for j, k in enumerate(keys) if j == 0 or keys[j - 1] != k]
    assert len(runs) == len(set(keys))                     # each batch is contiguous


STABILITY = {"model": {"n_elements": 5}, "sweep": {"study": "stability", "samples": 2,
             "seed": 3, "grid": {"controller.gain": {"start": 0.5, "stop": 20.0, "num": 9},
                                 "sampling.sample_time": [2e-4, 1e-3],
                                 "loop.actuator": [1, 3]},
             "random": {"damping.alpha": {"mean": 0.159, "std": 0.02}}}}


def _table(res):
    return [[r[c] for c in res.sweep.columns] for r in res.rows]


def test_executors_give_identical_tables(tmp_path):
    sweep = sweep_from_dict(STABILITY)
    serial = run_sweep(sweep, workers=0)
    assert serial.failed == 0 and serial.executor == "serial"
    threads = run_sweep(sweep, workers=2)
    assert threads.executor == "threads" and threads.workers == 2
    small = run_sweep(sweep, workers=3, chunk_size=5, executor="threads")
    procs = run_sweep(sweep, tmp_path / "p.csv", workers=2, chunk_size=7,
                      executor="processes")
    assert procs.executor == "processes"
    for other in (threads, small, procs):
        assert _table(other) == _table(serial)
    with open(tmp_path / "p.csv") as fh:
        rows = sorted(csv.DictReader(fh), key=lambda r: int(r["point"]))
    assert [float(r["growth_rate"]) for r in rows] == [r["growth_rate"] for r in serial.rows]
    with pytest.raises(ValueError, match="executor must be one of 'auto', 'processes', "
                                         "'threads', got 'fibers'"):
        run_sweep(sweep, workers=2, executor="fibers")


def test_auto_runs_a_large_stability_sweep_on_processes(tmp_path, monkeypatch):
    # from PROCESS_POINTS pending points 'auto' takes worker processes (the whole point in
    # parallel), below it and on one worker threads; the rows are the serial ones and the
    # CSV holds them all, exactly as parsed back
    from beamavc.analyses.sweep import executors

    sweep = sweep_from_dict(STABILITY)
    serial = run_sweep(sweep, workers=0)
    assert run_sweep(sweep, workers=2).executor == "threads"      # 72 < PROCESS_POINTS
    monkeypatch.setattr(executors, "PROCESS_POINTS", sweep.n_points)
    assert run_sweep(sweep, workers=1).executor == "threads"
    big = run_sweep(sweep, tmp_path / "big.csv", workers=2)
    assert big.executor == "processes" and _table(big) == _table(serial)
    with open(tmp_path / "big.csv") as fh:
        rows = sorted(csv.DictReader(fh), key=lambda r: int(r["point"]))
    assert [float(r["growth_rate"]) for r in rows] == [r["growth_rate"] for r in serial.rows]
    executors.shutdown_pools()


@pytest.mark.needs("distributed")
def test_dask_threaded_and_synchronous_schedulers():
    import dask
    import distributed

    sweep = sweep_from_dict(STABILITY)
    serial = run_sweep(sweep, workers=0)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            res = run_sweep(sweep, scheduler=client, chunk_size=6)
    assert res.executor == "dask" and _table(res) == _table(serial)
    # run_chunk on dask's local schedulers (threads: concurrent calls in one process)
    spec = sweep.to_dict()
    chunks = [sweep.points(list(range(i, min(i + 10, sweep.n_points))))
              for i in range(0, sweep.n_points, 10)]
    tasks = [dask.delayed(run_chunk)(spec, ch) for ch in chunks]
    for scheduler in ("synchronous", "threads"):
        out = dask.compute(*tasks, scheduler=scheduler)
        rows = sorted((r for ch in out for r in ch), key=lambda r: r["point"])
        assert [[r[k] for k in OUTPUTS] for r in rows] == \
            [[r[k] for k in OUTPUTS] for r in serial.rows]


def test_cli_options_columns_and_json_keys_unchanged(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('[model]\nn_elements = 5\n[sweep]\nstudy = "stability"\n'
                    '[sweep.grid]\n"controller.gain" = { start = 1.0, stop = 10.0, num = 6 }\n'
                    '"sampling.sample_time" = [1e-4, 1e-3]\n')
    out = tmp_path / "r.csv"
    assert main(["sweep", str(path), "--csv", str(out), "-j", "2", "--chunk-size", "3",
                 "--quiet"]) == 0
    assert "12 points (0 resumed, 12 computed" in capsys.readouterr().out
    with open(out) as fh:
        header = next(csv.reader(fh))
    assert header == ["sweep_id", "point", "sample", "controller.gain",
                      "sampling.sample_time", "stable", "growth_rate", "min_damping",
                      "f1_closed_hz", "zeta1_closed", "status"]
    assert main(["sweep", str(path), "--json", "-j", "0", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"sweep_id", "study", "n_points", "computed", "failed", "elapsed_s",
                         "workers", "parameters", "outputs", "rows", "metadata"}
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    text = capsys.readouterr().out
    assert all(opt in text for opt in ("--workers", "-j", "--scheduler", "--chunk-size",
                                       "--quiet", "--csv", "--restart", "--parquet", "--x",
                                       "--y", "--plot", "--json", "--force"))


def test_process_pool_persists_and_is_dropped_after_a_failure():
    from beamavc import _pool

    sweep = sweep_from_dict({"sweep": {"study": "modes", "modes": 1, "grid": {
        "beam.density": {"start": 7000.0, "stop": 8000.0, "num": 8}}}})
    first = run_sweep(sweep, workers=2, chunk_size=2)
    pool = _pool.shared_pool(2)
    again = run_sweep(sweep, workers=2, chunk_size=3)
    assert _pool.shared_pool(2) is pool and first.executor == "processes"
    assert [r["f1_hz"] for r in again.rows] == [r["f1_hz"] for r in first.rows]

    def stop(done, total, elapsed):
        if done:
            raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError, match="interrupted"):
        run_sweep(sweep, workers=2, chunk_size=1, progress=stop)
    assert 2 not in _pool._POOLS                    # a failed sweep ends its pool
    assert run_sweep(sweep, workers=2).rows == first.rows
    _pool.shutdown_pools()
    assert not _pool._POOLS
