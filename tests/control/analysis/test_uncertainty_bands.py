"""Uncertainty bands: the enclosure holds the loop transfer of every point of the box
(points drawn independently, loops rebuilt through the public API), a gain range is
exact, the root-locus cloud is the rebuilt loops' closed-loop eigenvalues; the CLI
writes the table and the figure."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamavc.control import FeedbackLoop
from beamavc.control.analysis.robust import loop_at
from beamavc.control.analysis.uncertainty_bands import loop_band, root_locus_cloud
from beamavc.paper.data import paper_model

MODEL = paper_model()
SISO = FeedbackLoop(MODEL, 5.0)
MIMO = FeedbackLoop(MODEL, [3.0, 3.0], [3, 5], [3, 5], "velocity")
F = np.geomspace(2.0, 900.0, 60)
E0 = MODEL.physical_parameter("youngs_modulus")
A0 = MODEL.damping.alpha
SISO_BAND = loop_band(SISO, "youngs_modulus=5,alpha=50", F, samples=8)
MIMO_BAND = loop_band(MIMO, "density=3,gain=0.5:1.5", F, samples=8)
RHO0 = MODEL.physical_parameter("density")


def _smax(L):
    L = np.asarray(L)
    return np.abs(L) if L.ndim == 1 else np.linalg.norm(L, 2, axis=(-2, -1))


@settings(max_examples=10, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1))
def test_enclosure_holds_every_point_of_the_box(a, b):
    for band, point, loop in (
            (SISO_BAND, {"youngs_modulus": E0 * (1 + 0.05 * a), "alpha": A0 * (1 + 0.5 * b)},
             SISO),
            (MIMO_BAND, {"density": RHO0 * (1 + 0.03 * a), "gain": 1 + 0.5 * b}, MIMO)):
        L = _smax(loop_at(loop, point).loop_response(F))
        assert np.all(L >= band.enclosed_low * (1 - 1e-9))
        assert np.all(L <= band.enclosed_high * (1 + 1e-9))


def test_nyquist_disks_hold_the_samples_and_the_bands_are_ordered():
    b = SISO_BAND
    for i, disks in enumerate(b.disks):
        for s in b.samples[:, i]:
            assert np.any(np.abs(s - disks[:, 0]) <= disks[:, 1].real * (1 + 1e-9) + 1e-15)
    for band in (SISO_BAND, MIMO_BAND):
        assert np.all(band.enclosed_low <= band.sampled_low * (1 + 1e-9))
        assert np.all(band.sampled_low <= band.sampled_high)
        assert np.all(band.sampled_high <= band.enclosed_high * (1 + 1e-9))
    # away from the resonances the enclosure is finite and not far from the samples
    assert np.isfinite(SISO_BAND.enclosed_high).mean() > 0.8


def test_a_gain_range_alone_is_exact():
    b = loop_band(SISO, "gain=4:6", F, samples=0)
    L = np.abs(SISO.loop_response(F))
    assert b.enclosed_low == pytest.approx(0.8 * L, rel=1e-12)
    assert b.enclosed_high == pytest.approx(1.2 * L, rel=1e-12)
    assert b.sampled_low == pytest.approx(0.8 * L, rel=1e-9)
    assert b.sampled_high == pytest.approx(1.2 * L, rel=1e-9)


def test_root_locus_cloud_is_the_rebuilt_loops_eigenvalues():
    gains = np.array([0.0, 4.0, 9.0])
    c = root_locus_cloud(SISO, "youngs_modulus=5", gains, samples=2)
    for p, row in zip(c.points, c.poles):
        loop = loop_at(SISO, p)
        for g, poles in zip(gains, row):
            A = loop.with_gain(g).closed_loop().A          # the assembled closed loop
            want = np.sort_complex(np.linalg.eigvals(A))
            assert np.allclose(np.sort_complex(poles), want, rtol=1e-7,
                               atol=1e-9 * np.abs(want).max())
    assert np.allclose(c.nominal[1], np.sort_complex(SISO.poles(4.0)))
    with pytest.raises(ValueError, match="leave gain out"):
        root_locus_cloud(SISO, "gain=1:2", gains)


def test_bad_input():
    with pytest.raises(ValueError, match="frequency_hz"):
        loop_band(SISO, "alpha=5", [0.0])
    with pytest.raises(ValueError, match="tip_mass and alpha enter the loop as a product"):
        loop_band(SISO, "tip_mass=0:0.01,alpha=5", F)


def test_a_tip_mass_band_holds_the_rebuilt_loops():
    # a tip mass enters the band through the certifier's pencil (M + m e e^T); the loops
    # rebuilt at points of the box (a MatrixModel with that mass) lie inside the enclosure
    band = loop_band(SISO, "tip_mass=0:0.01", F, samples=4)
    for m in (0.0, 0.0037, 0.01):
        L = _smax(loop_at(SISO, {"tip_mass": m}).loop_response(F))
        assert np.all(L >= band.enclosed_low * (1 - 1e-9))
        assert np.all(L <= band.enclosed_high * (1 + 1e-9))


def test_plots_draw(tmp_path):
    from beamavc.plots import save_figure
    from beamavc.plots.certify import plot_band_figure

    cloud = root_locus_cloud(SISO, "youngs_modulus=5", [0.0, 5.0], samples=1)
    fig = plot_band_figure(SISO_BAND, cloud)
    assert len(fig.axes) >= 3
    assert save_figure(fig, tmp_path / "b.png").stat().st_size > 1000
    assert len(plot_band_figure(MIMO_BAND).axes) >= 1


def test_cli_bands_csv_and_figure(tmp_path, capsys):
    from beamavc.cli import main

    out = tmp_path / "band.csv"
    assert main(["robust", "--uncertainty", "youngs_modulus=5", "--bands", str(out),
                 "--points", "20", "--fmin", "2", "--fmax", "900", "--quiet", "--gain",
                 "5"]) == 0
    rows = list(csv.reader(out.read_text().splitlines()))
    assert rows[0] == ["frequency_hz", "nominal_abs", "sampled_low", "sampled_high",
                       "enclosed_low", "enclosed_high"]
    f = np.array([float(r[0]) for r in rows[1:]])
    assert f == pytest.approx(np.geomspace(2, 900, 20))
    nominal = np.abs(SISO.loop_response(f))
    assert np.array([float(r[1]) for r in rows[1:]]) == pytest.approx(nominal, rel=1e-12)
    png = tmp_path / "band.png"
    assert main(["robust", "--uncertainty", "youngs_modulus=5", "--bands", str(png),
                 "--points", "20", "--samples", "2", "--quiet"]) == 0
    assert png.stat().st_size > 1000
    capsys.readouterr()
    assert main(["robust", "--uncertainty", "youngs_modulus=5", "--bands",
                 str(tmp_path / "b.txt")]) == 2
    assert "--bands file must end in" in capsys.readouterr().err
