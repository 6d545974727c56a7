"""Issue 33: the readers and commands under hostile files, faults and extreme values.

Each case failed before the fix: a FIFO or ``/dev/zero`` plant hung (run with a
timeout), ``reproduce --force`` deleted any folder (tests/test_reproduce.py),
readers quadratic in their input (timed at two sizes: the *ratio* is asserted,
not the time), a zip bomb decompressed, memory exhausted instead of refused,
wrong data accepted silently, internal errors, a symbolic link bypassing the
sweep lock, slow and noisy interruptions, raw control characters echoed.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from beamavc.cli import main

ENV = {**os.environ, "PYTHONWARNINGS": ""}


def _cli(*args, env=None, timeout=60, cwd=None, stdout=subprocess.PIPE):
    return subprocess.run([sys.executable, "-m", "beamavc", *map(str, args)], stdout=stdout,
                          stderr=subprocess.PIPE, text=True, timeout=timeout, cwd=cwd,
                          env={**ENV, **(env or {})}, check=False)


def _one_line(err: str) -> str:
    lines = [x for x in err.strip().splitlines() if ": warning: " not in x]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _plant_arrays(n=2):
    return {"A": -np.eye(n), "B": np.ones((n, 1)), "C": np.ones((1, n))}


# ------------------------------------------------------------------ 1. hangs
needs_mkfifo = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")


@needs_mkfifo
@pytest.mark.parametrize("name", ["p.mat", "p.npz"])
def test_fifo_plant_is_refused_without_reading(tmp_path, name):
    fifo = tmp_path / name
    os.mkfifo(fifo)
    r = _cli("plant", fifo, timeout=60)          # hung forever before the fix
    assert r.returncode == 2
    line = _one_line(r.stderr)
    assert str(fifo) in line and "FIFO" in line


@needs_mkfifo
def test_fifo_matrix_market_member_is_refused(tmp_path):
    import scipy.io

    d = tmp_path / "plant"
    d.mkdir()
    for key, a in _plant_arrays().items():
        if key != "A":
            scipy.io.mmwrite(str(d / f"{key}.mtx"), a)
    os.mkfifo(d / "A.mtx")
    r = _cli("plant", d, timeout=60)
    assert r.returncode == 2 and "FIFO" in _one_line(r.stderr)


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_matrix_market_linked_to_dev_zero_is_refused(tmp_path):
    import scipy.io

    d = tmp_path / "plant"
    d.mkdir()
    for key, a in _plant_arrays().items():
        if key != "A":
            scipy.io.mmwrite(str(d / f"{key}.mtx"), a)
    (d / "A.mtx").symlink_to("/dev/zero")
    r = _cli("plant", d, timeout=60)
    assert r.returncode == 2 and "a device" in _one_line(r.stderr)


# ------------------------------------------------------------------ 3. linear readers
def _ratio(fn, small, large, repeat=3):
    """min time of fn(large) / min time of fn(small) (+ 5 ms each against timer noise)."""
    def best(arg):
        times = []
        for _ in range(repeat):
            t = time.perf_counter()
            fn(arg)
            times.append(time.perf_counter() - t)
        return min(times) + 5e-3
    best(small)                                   # warm-up (imports)
    return best(large) / best(small)


@pytest.mark.slow
def test_uff_mode_shapes_read_in_linear_time(tmp_path):
    pytest.importorskip("pyuff")
    from beamavc.measured.modal_model import ModalModel
    from beamavc.measured.uff import read_uff, write_uff

    files = {}
    rng = np.random.default_rng(33)
    for n in (5000, 20000):
        m = ModalModel([10.0, 30.0], [0.01, 0.02], rng.standard_normal((n, 2)),
                       points=[(i + 1, 3) for i in range(n)])
        files[n] = write_uff(tmp_path / f"m{n}.uff", modes=m)
    # 4x the nodes: a linear reader takes ~4x (before: nodes.index, ~11x)
    assert _ratio(lambda n: read_uff(files[n]), 5000, 20000) < 8
    got = read_uff(files[20000]).modes
    assert got.points[:2] == ((1, 3), (2, 3)) and got.shapes.shape == (20000, 2)


def test_deeply_dotted_study_key_is_refused_in_linear_time(tmp_path):
    from beamavc.study import read_study_values

    def file_of(n):
        f = tmp_path / f"deep{n}.toml"
        f.write_text("a" + ".a" * n + " = 1\n")
        return f

    files = {n: file_of(n) for n in (3000, 12000)}

    def refuse(n):
        with pytest.raises(ValueError, match="nested more than 8 levels"):
            read_study_values(files[n])

    assert _ratio(refuse, 3000, 12000) < 8          # before: quadratic, ~16x


def test_dotted_key_scan_ignores_dots_in_strings_and_comments():
    from beamavc.study._toml_guard import check_dotted_keys

    text = ('# a.b.c.d.e.f.g.h.i.j.k\nnote = "x.y.z.w.v.u.t.s.r.q.p"\n'
            "lit = 'a.b.c.d.e.f.g.h.i.j'\nml = \"\"\"\na.b.c.d.e.f.g.h.i.j = 1\n\"\"\"\n"
            "[beam]\nlength = 1.5\n[sweep.grid]\n\"controller.gain\" = [0.5, 1.5]\n")
    assert check_dotted_keys(text, 8)
    assert not check_dotted_keys("a.b.c.d.e.f.g.h.i = 1\n", 8)
    assert not check_dotted_keys("[a.b.c.d.e.f.g.h.i]\n", 8)


# ------------------------------------------------------------------ 4. zip bomb, memory
def _npz_with_bomb(path, bomb_bytes):
    """A plant .npz plus an unused member that inflates to ``bomb_bytes`` of zeros."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for key, a in _plant_arrays().items():
            with z.open(f"{key}.npy", "w") as fh:
                np.lib.format.write_array(fh, a)
        with z.open("junk.npy", "w", force_zip64=True) as fh:
            np.lib.format.write_array_header_1_0(
                fh, {"descr": "<f8", "fortran_order": False, "shape": (bomb_bytes // 8,)})
            block = bytes(1 << 20)
            for _ in range(bomb_bytes >> 20):
                fh.write(block)
    return path


_PEAK = """
import resource, sys
from beamavc.io.plants import read_plant
p = read_plant(sys.argv[1])
assert p.system.A.shape == (2, 2)
try:   # this image's peak (ru_maxrss keeps the parent's from before the exec)
    print(next(int(x.split()[1]) for x in open("/proc/self/status") if x.startswith("VmHWM")))
except (OSError, StopIteration):
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


@pytest.mark.slow
def test_unused_npz_member_is_never_decompressed(tmp_path):
    bomb = _npz_with_bomb(tmp_path / "bomb.npz", 400 << 20)      # 400 MiB inflated
    assert bomb.stat().st_size < 2 << 20                          # < 2 MiB on disk
    plain = tmp_path / "plain.npz"
    np.savez(plain, **_plant_arrays())

    def peak_kib(f):
        r = subprocess.run([sys.executable, "-c", _PEAK, str(f)], capture_output=True,
                           text=True, env=ENV, timeout=120, check=False)
        assert r.returncode == 0, r.stderr
        return int(r.stdout.strip())

    # before: the 400 MiB member was decompressed (peak RSS + 400 MiB)
    assert peak_kib(bomb) - peak_kib(plain) < 100 * 1024


@pytest.mark.slow
def test_unused_mat_variable_is_never_decompressed(tmp_path):
    import scipy.io

    plain = tmp_path / "plain.mat"
    scipy.io.savemat(str(plain), _plant_arrays(), do_compression=True)
    bomb = tmp_path / "bomb.mat"        # the unused variable first: scanned past
    scipy.io.savemat(str(bomb), {"junk": np.zeros(40_000_000), **_plant_arrays()},
                     do_compression=True)
    assert bomb.stat().st_size < 2 << 20

    def peak_kib(f):
        r = subprocess.run([sys.executable, "-c", _PEAK, str(f)], capture_output=True,
                           text=True, env=ENV, timeout=120, check=False)
        assert r.returncode == 0, r.stderr
        return int(r.stdout.strip())

    # before: scipy inflated a whole zlib block of it (~250 MiB) to read its header
    assert peak_kib(bomb) - peak_kib(plain) < 60 * 1024


def test_npz_member_declaring_more_than_it_holds_is_refused(tmp_path):
    from beamavc.io.plants import read_plant

    f = tmp_path / "liar.npz"
    with zipfile.ZipFile(f, "w") as z:
        for key, a in _plant_arrays().items():
            with z.open(f"{key}.npy", "w") as fh:
                if key == "A":   # a header claiming 8 TB of data, then 32 bytes
                    np.lib.format.write_array_header_1_0(
                        fh, {"descr": "<f8", "fortran_order": False,
                             "shape": (10 ** 6, 10 ** 6)})
                    fh.write(bytes(32))
                else:
                    np.lib.format.write_array(fh, a)
    with pytest.raises(ValueError, match="declares 8000000000000 bytes") as exc:
        read_plant(f)
    assert str(f) in str(exc.value) and "'A'" in str(exc.value)


def test_imported_plant_honours_the_memory_limit(tmp_path, monkeypatch, capsys):
    f = tmp_path / "big.npz"
    n = 1200
    np.savez(f, A=-np.eye(n), B=np.ones((n, 1)), C=np.ones((1, n)))
    monkeypatch.setenv("BEAMAVC_MEMORY_LIMIT", "8M")   # the 11.5 MB A itself: refused
    assert main(["plant", str(f)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert str(f) in line and "needs about" in line and "BEAMAVC_MEMORY_LIMIT" in line
    monkeypatch.setenv("BEAMAVC_MEMORY_LIMIT", "40M")  # reads A, refuses the dense analysis
    # (6 dense 1200 x 1200 arrays: 69 MB)
    assert main(["plant", str(f)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert f"imported plant of {n} states" in line
    monkeypatch.setenv("BEAMAVC_MEMORY_LIMIT", "1G")
    assert main(["plant", str(f)]) == 0


_RLIMIT = """
import resource, sys
from beamavc import _memory
limit = 3 << 30
resource.setrlimit(resource.RLIMIT_AS, (limit, resource.getrlimit(resource.RLIMIT_AS)[1]))
avail, source = _memory.available_bytes()
print(avail, source)
from beamavc.cli import main
sys.exit(main(["frf", "--points", "100000000"]))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS and /proc")
def test_memory_estimate_honours_ulimit_v():
    env = {k: v for k, v in ENV.items() if k != "BEAMAVC_MEMORY_LIMIT"}
    r = subprocess.run([sys.executable, "-c", _RLIMIT], capture_output=True, text=True,
                       env=env, timeout=120, check=False)
    avail, source = r.stdout.split(maxsplit=1)
    if "address-space" not in source:   # a cgroup or MemAvailable even below 3 GiB
        pytest.skip(f"the machine's limit is lower than the test's ({source.strip()})")
    assert int(avail) < 3 << 30
    assert r.returncode == 2            # was: allocated, then "out of memory", exit 1
    line = _one_line(r.stderr)
    assert "points = 100000000" in line and "ulimit -v" in line


@pytest.mark.parametrize("argv, what", [
    (["frf", "--points", "1000000000000"], "points = 1000000000000"),
    (["frf", "--points", "100000000"], "points = 100000000"),
    (["convergence", "--points", "1000000000"], "points = 1000000000"),
    (["placement", "-N", "100000"], "100000 actuator x 100000 sensor"),
    (["plant", "--form", "physical", "-N", "30000"], "30000 degrees of freedom"),
])
def test_memory_refused_before_allocating(argv, what, monkeypatch, capsys):
    monkeypatch.setenv("BEAMAVC_MEMORY_LIMIT", "1G")
    t0 = time.perf_counter()
    assert main(argv) == 2                                   # was 1 "out of memory"
    line = _one_line(capsys.readouterr().err)
    assert what in line and "needs about" in line
    assert time.perf_counter() - t0 < 60


# ------------------------------------------------------------------ 5. silently wrong data
def _write(kind, path, data):
    import scipy.io

    if kind == "mat":
        scipy.io.savemat(str(path), data)
    elif kind == "npz":
        np.savez(path, **data)
    else:
        path.mkdir()
        for k, v in data.items():
            scipy.io.mmwrite(str(path / f"{k}.mtx"), np.atleast_2d(v))
    return path


@pytest.mark.parametrize("kind", ["mat", "npz", "mtx"])
def test_complex_state_matrix_is_refused(tmp_path, kind):
    from beamavc.io.plants import read_plant

    data = _plant_arrays()
    data["A"] = data["A"] + 0.5j * np.eye(2)
    f = _write(kind, tmp_path / (f"p.{kind}" if kind != "mtx" else "p"), data)
    with pytest.raises(ValueError, match=r"A is complex \(largest \|imaginary part\| 0.5\)"):
        read_plant(f)           # was: made real with a ComplexWarning
    assert _cli("plant", f).returncode == 2


def test_complex_with_zero_imaginary_part_is_read_as_real(tmp_path):
    from beamavc.io.plants import read_plant

    data = _plant_arrays()
    data["A"] = data["A"] + 0j
    p = read_plant(_write("npz", tmp_path / "p.npz", data))
    np.testing.assert_array_equal(p.system.A, -np.eye(2))
    assert not np.iscomplexobj(p.system.A)


def test_node_metadata_checked_against_the_matrices(tmp_path):
    from beamavc.io.plants import read_plant

    data = {**_plant_arrays(), "output_nodes": np.array([1, 2, 3])}   # 3 nodes, 1 output
    with pytest.raises(ValueError, match="output_nodes has 3 entries, expected 1"):
        read_plant(_write("npz", tmp_path / "p.npz", data))
    data = {**_plant_arrays(), "input_nodes": np.array([0.5])}
    with pytest.raises(ValueError, match="input_nodes must be node numbers"):
        read_plant(_write("npz", tmp_path / "q.npz", data))
    data = {**_plant_arrays(), "input_nodes": np.array([4]), "output_nodes": np.array([2])}
    p = read_plant(_write("npz", tmp_path / "r.npz", data))
    assert p.system.input_nodes == (4,) and p.system.output_nodes == (2,)


def _modes_uff(tmp_path, name="mm.uff"):
    from beamavc.measured.modal_model import ModalModel
    from beamavc.measured.uff import write_uff

    m = ModalModel([10.0], [0.01], [[0.5], [1.0], [1.5]],
                   points=[(101, 3), (102, 3), (103, 3)])
    return write_uff(tmp_path / name, modes=m)


def test_infinite_modal_mass_is_refused(tmp_path):
    pytest.importorskip("pyuff")
    from beamavc.measured.uff import UffError, read_uff

    p = _modes_uff(tmp_path)
    text = p.read_text()
    assert "  1.59155e+00  1.00000e+00" in text      # frequency, modal mass of mode 1
    p.write_text(text.replace("  1.59155e+00  1.00000e+00", "  1.59155e+00          inf"))
    with pytest.raises(UffError, match="modal mass must be a finite number > 0, got inf"):
        read_uff(p)                         # was: a zero mode shape, correlate exit 0
    r = _cli("correlate", p, "-N", "5")
    assert r.returncode == 2 and "modal mass" in _one_line(r.stderr)


def test_extreme_unit_factors_refused_after_conversion(tmp_path):
    pyuff = pytest.importorskip("pyuff")
    from beamavc.measured.uff import UffError, read_frfs

    x = np.linspace(1.0, 50.0, 50)
    frf = pyuff.prepare_58(binary=0, func_type=4, rsp_node=3, rsp_dir=3, ref_node=1,
                           ref_dir=3, data=np.full(x.size, 2.0 + 0j), x=x, id1="t",
                           rsp_ent_name="b", ref_ent_name="b", abscissa_spacing=1,
                           abscissa_spec_data_type=18, ordinate_spec_data_type=8,
                           orddenom_spec_data_type=13)
    good = pyuff.prepare_164(units_code=5, units_description="mm", temp_mode=1, length=1e3,
                             force=1.0, temp=1.0, temp_offset=273.15)
    bad = dict(good, length=1e300, force=1e-300)  # each finite > 0: 2 m/N -> 2e-600 = 0
    for name, units in (("good", good), ("bad", bad)):
        pyuff.UFF(str(tmp_path / f"{name}.uff")).write_sets([units, frf], mode="add")
    (fr,) = read_frfs(tmp_path / "good.uff")
    np.testing.assert_allclose(fr.response, 2e-3)
    with pytest.raises(UffError, match="overflow or vanish after the unit conversion"):
        read_frfs(tmp_path / "bad.uff")               # was: an all-zero FRF


def test_frf_fmax_beyond_any_structure_is_refused(tmp_path, capsys):
    out = tmp_path / "f.csv"
    assert main(["frf", "--fmax", "1e300", "--csv", str(out)]) == 2   # wrote NaN, exit 0
    line = _one_line(capsys.readouterr().err)
    assert "--fmax must be <= 1e+12 Hz, got 1e+300" in line and not out.exists()


# ------------------------------------------------------------------ 6. internal errors
def test_tiny_patch_is_a_one_line_error_naming_the_option(capsys):
    assert main(["frf", "--actuator-patch", "0:5e-324"]) == 2      # was StopIteration
    line = _one_line(capsys.readouterr().err)
    assert "--actuator-patch" in line and "1e-09 m" in line


def test_root_locus_gain_beyond_the_model_is_refused(capsys):
    assert main(["rlocus", "--max-gain", "1e308"]) == 2             # was IndexError
    line = _one_line(capsys.readouterr().err)
    assert "--max-gain must be <=" in line and "1e+308" in line


def test_robust_with_heavy_damping_finishes(capsys):
    # was: RuntimeError from differential_evolution (a NaN in the fast eigenvalue path)
    assert main(["robust", "-N", "8", "--uncertainty", "youngs_modulus=5", "--beta", "3",
                 "--maxiter", "3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert 0 < data["worst_critical_gain"] <= data["nominal_critical_gain"]
    # the nominal critical gain, checked by the dense eigenvalues of the assembled closed
    # loop (an independent method): stable 2 % below, unstable 2 % above
    from beamavc.cli import build_parser
    from beamavc.cli._options import model_from_args
    from beamavc.cli.margin import loop_from_args

    args = build_parser().parse_args(["robust", "-N", "8", "--uncertainty",
                                      "youngs_modulus=5", "--beta", "3"])
    loop = loop_from_args(args, model_from_args(args), 1.0)
    g = data["nominal_critical_gain"]
    grow = [np.linalg.eigvals(loop.with_gain(g * f).closed_loop().A).real.max()
            for f in (0.98, 1.02)]
    assert grow[0] < 0 < grow[1]


def test_lapack_never_writes_to_stdout():
    r = _cli("margin", "--kp", "1e308", "--json")
    assert "On entry to" not in r.stdout            # corrupted --json before the fix
    assert r.stdout == ""
    assert r.returncode == 2
    assert "too large" in r.stderr.strip().splitlines()[-1]
    ok = _cli("modes", "--json")
    assert ok.returncode == 0 and json.loads(ok.stdout)


_XERBLA = """
import sys
import numpy as np
import scipy.linalg
import beamavc.cli as cli

def command(argv):
    try:   # LAPACK's xerbla prints '** On entry to DGEBAL ...' on descriptor 1
        scipy.linalg.eigvals(np.full((3, 3), np.inf), check_finite=False)
    except ValueError:
        pass
    print('{"ok": 1}')
    return 0

cli._main = command
if sys.argv[1] == "python":
    code = cli.main(["modes", "--json"])
    print("after", code)              # the caller's standard output is back
    sys.stdout.flush()
    sys.exit(code)
sys.argv = ["beamavc", "modes", "--json"]
sys.exit(cli.main())
"""


@pytest.mark.parametrize("path", ["console", "python"])
def test_c_libraries_never_write_to_stdout_on_either_path(path):
    # the redirect was in the console script only: main(argv) from Python let LAPACK's
    # messages into --json
    r = subprocess.run([sys.executable, "-c", _XERBLA, path], capture_output=True,
                       text=True, env=ENV, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "On entry to" in r.stderr           # the message is kept, on stderr
    lines = r.stdout.splitlines()
    assert json.loads(lines[0]) == {"ok": 1}
    assert lines[1:] == (["after 0"] if path == "python" else [])


# ------------------------------------------------------------------ 7. sweeps
SWEEP = """
[sweep]
study = "{study}"
[sweep.grid]
"controller.gain" = {{ start = 0.0, stop = 10.0, num = {num} }}
"""

_HOLD = """
import sys, time
from pathlib import Path
from beamavc.analyses.sweep.store import lock_output
release = lock_output(Path(sys.argv[1]))
print("locked", flush=True)
time.sleep(60)
"""


def test_sweep_lock_follows_symbolic_links(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(SWEEP.format(study="stability", num=20))
    real = tmp_path / "real.csv"
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(real)],
                              stdout=subprocess.PIPE, text=True, env=ENV)
    try:
        assert holder.stdout.readline().strip() == "locked"
        r = _cli("sweep", f, "--csv", link, "-j", "0", "-q")     # ran concurrently before
        assert r.returncode == 1
        assert "being written by another sweep" in _one_line(r.stderr)
        assert not real.exists()
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()


def _children(pid: int) -> list[int]:
    try:
        return [int(x) for x in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _workers(pid: int) -> list[int]:
    out = []
    for c in _children(pid):
        try:
            if "spawn_main" in Path(f"/proc/{c}/cmdline").read_text(errors="replace"):
                out.append(c)
        except OSError:
            pass
    return out


#: a sweep of minutes whatever the machine: 2,000 distinct FE models (no shared cache)
LONG_SWEEP = """
[model]
kind = "fe"
n_elements = 150
[sweep]
study = "critical_gain"
[sweep.grid]
"beam.length" = { start = 1.0, stop = 2.0, num = 2000 }
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("when, to", [("start-up", "group"), ("running", "group"),
                                      ("running", "parent")])
@pytest.mark.slow
def test_interrupted_process_sweep_ends_fast_and_quietly(tmp_path, sig, when, to):
    """Ctrl-C reaches the whole process group (workers still importing printed their
    tracebacks); ``kill PID`` only the parent, which waited for the running chunks.
    The sweep is far longer than the 2 s before the signal, whatever the machine: each
    point is a new FE model (beam length) of 150 elements, a full critical gain of ~0.5
    s CPU that no cache shares, so 2,000 points take minutes. (The earlier 400,000
    points of one cached loop made the parent build a 200 MB point set for 6-9 s under
    load before the first worker started, and free it inside the timed clean-up: the
    start-up case was flaky under load.)"""
    f = tmp_path / "s.toml"
    f.write_text(LONG_SWEEP)
    p = subprocess.Popen([sys.executable, "-m", "beamavc", "sweep", str(f), "--csv",
                          str(tmp_path / "o.csv"), "-j", "2", "-q"], env=ENV,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        deadline = time.time() + 60
        while time.time() < deadline and p.poll() is None and not _workers(p.pid):
            time.sleep(0.01)
        if when == "running":
            time.sleep(2.0)
        assert p.poll() is None, "the sweep ended before the signal"
        t0 = time.perf_counter()
        if to == "group":
            os.killpg(p.pid, sig)
        else:
            p.send_signal(sig)
        _, err = p.communicate(timeout=60)
        elapsed = time.perf_counter() - t0
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 130, err
    assert err.strip() == "beamavc sweep: interrupted"   # no worker tracebacks
    assert elapsed < 1.0                                  # was 9-15 s
    assert not (tmp_path / ".o.csv.lock").exists()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc")
@pytest.mark.parametrize("sig, to", [(signal.SIGINT, "group"), (signal.SIGTERM, "parent")])
@pytest.mark.slow
def test_interrupted_robust_workers_end_fast_and_quietly(sig, to):
    """``robust --workers`` runs on the sweep's pool (:func:`pool_of`): it waited for its
    running evaluations (a few seconds each on this FE model) after a Ctrl-C."""
    p = subprocess.Popen([sys.executable, "-m", "beamavc", "robust", "--model", "fe", "-N",
                          "150", "--uncertainty", "youngs_modulus=5,density=5,alpha=50",
                          "--maxiter", "1000", "--workers", "2"], env=ENV,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        deadline = time.time() + 60
        while time.time() < deadline and p.poll() is None and not _workers(p.pid):
            time.sleep(0.01)
        time.sleep(2.0)
        assert p.poll() is None, "the search ended before the signal"
        t0 = time.perf_counter()
        if to == "group":
            os.killpg(p.pid, sig)
        else:
            p.send_signal(sig)
        out, err = p.communicate(timeout=60)
        elapsed = time.perf_counter() - t0
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 130, err
    assert err.strip() == "beamavc robust: interrupted"   # no worker tracebacks
    assert out == ""
    assert elapsed < 1.0                                   # was 3 s (the running chunk)


def test_robust_workers_agree_with_a_serial_map(capsys):
    from beamavc._pool import pool_map, pool_of
    from beamavc.control.analysis.robust import parse_uncertainties, robust_critical_gain

    spec = "youngs_modulus=5,alpha=50"
    assert main(["robust", "--uncertainty", spec, "--maxiter", "2", "--workers", "2",
                 "--json"]) == 0
    pooled = json.loads(capsys.readouterr().out)
    # the same search ('deferred' updating: a map of the population) mapped in this process
    from beamavc import FeedbackLoop, LumpedBeam

    loop = FeedbackLoop(LumpedBeam(), actuator=1, sensor=5, controller=1.0)
    serial = robust_critical_gain(loop, parse_uncertainties(spec), maxiter=2,
                                  workers=lambda f, xs: list(map(f, xs)))
    assert pooled["worst_critical_gain"] == pytest.approx(serial.worst_gain,
                                                          rel=1e-12)
    assert pooled["evaluations"] == serial.evaluations
    with pool_of(2) as pool:                       # order kept across chunks
        assert pool_map(pool, abs, range(-20, 3), chunksize=4) == [abs(x) for x in
                                                                    range(-20, 3)]



_KEPT_QUEUES = """
import os
from beamavc._pool import abandon_pool, process_pool
if __name__ == "__main__":
    pool = process_pool(1)
    print(pool.submit(abs, -3).result())
    kept = [pool._call_queue, pool._result_queue]  # as an interrupted start's worker holds them
    abandon_pool(pool)
    os._exit(0)                                    # as the command line ends after Ctrl-C
"""


def test_an_abandoned_pool_leaks_no_semaphore():
    """The rare tail of the start-up Ctrl-C case above, made certain: a pool's queues
    still referenced when the process ends by ``os._exit`` (the CLI's exit 130) left
    five named semaphores that the resource tracker reported as leaked on stderr."""
    r = subprocess.run([sys.executable, "-c", _KEPT_QUEUES], env=ENV, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "3"
    assert "leaked" not in r.stderr and r.stderr.strip() == ""


# ------------------------------------------------------------------ 8. output hygiene
def test_control_characters_from_a_file_are_escaped(tmp_path):
    import scipy.io

    f = tmp_path / "esc.mat"
    scipy.io.savemat(str(f), {**_plant_arrays(1),
                              "InputName": np.array(["in\x1b[2J\nX"], dtype=object),
                              "OutputName": np.array(["out\x07"], dtype=object)})
    r = _cli("plant", f)
    assert r.returncode == 0
    assert "\x1b" not in r.stdout and "\x07" not in r.stdout
    assert "in\\x1b[2J\\nX" in r.stdout and "out\\x07" in r.stdout
    bad = tmp_path / "p\x1b[31m.mat"          # the path itself echoed in an error
    bad.write_bytes(b"not a mat file")
    r = _cli("plant", bad)
    assert r.returncode == 2 and "\x1b" not in r.stderr and "\\x1b[31m" in r.stderr


@pytest.mark.slow
def test_plant_mat_honours_source_date_epoch(tmp_path):
    out = tmp_path / "p.mat"
    r = _cli("plant", "--mat", out, env={"SOURCE_DATE_EPOCH": "1700000000"})
    assert r.returncode == 0, r.stderr
    header = out.read_bytes()[:116]
    assert b"Created on: Tue Nov 14 22:13:20 2023" in header   # was the current date
    first = out.read_bytes()
    time.sleep(1.1)
    r = _cli("plant", "--mat", out, "--force", env={"SOURCE_DATE_EPOCH": "1700000000"})
    assert r.returncode == 0 and out.read_bytes() == first


@pytest.mark.parametrize("argv", [["modes", "--csv", "{d}/m.csv"],
                                  ["reproduce", "--out", "{d}/res", "-q"]])
def test_no_permission_is_exit_1_like_proc(tmp_path, monkeypatch, capsys, argv):
    # root writes anywhere: the read-only folder is what os.access reports
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, *a, **k: False
                        if Path(p) == ro and mode & os.W_OK else real(p, mode, *a, **k))
    argv = [a.format(d=ro) for a in argv]
    assert main(argv) == 1            # was 2, while /proc was 1 (docs: no permission is 1)
    line = _one_line(capsys.readouterr().err)
    assert str(ro) in line and "not writable" in line
    assert list(ro.iterdir()) == []


def test_csv_and_plot_are_complete_or_absent_together(tmp_path, monkeypatch, capsys):
    import matplotlib.figure

    def full(self, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    csv, png = tmp_path / "f.csv", tmp_path / "f.png"
    assert main(["frf", "--csv", str(csv), "--plot", str(png)]) == 1
    line = _one_line(capsys.readouterr().err)
    assert str(png) in line and "no space left" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == []   # the CSV was left before
    csv.write_text("old\n")
    assert main(["frf", "--csv", str(csv), "--plot", str(png), "--force"]) == 1
    capsys.readouterr()
    assert csv.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == \
        ["f.csv"]


@pytest.mark.parametrize("call, name", [
    (lambda: __import__("beamavc").simulate("beam"), "model"),
    (lambda: __import__("beamavc").hinf_norm([1, 2]), "system"),
    (lambda: __import__("beamavc").modal_truncation(None, 2), "system"),
    (lambda: __import__("beamavc").balanced_truncation({"A": 1}, 2), "system"),
    (lambda: __import__("beamavc").hankel_singular_values(3.0), "system"),
])
def test_wrong_objects_are_a_type_error_naming_the_parameter(call, name):
    # were AttributeError ('str' object has no attribute 'n_dof', ...)
    with pytest.raises(TypeError, match=rf"^{name} must be a "):
        call()


def test_stiffness_factor_of_a_huge_element_count_is_finite():
    from beamavc import stiffness_factor

    # was OverflowError (int too large to convert to float); eta -> 1 as N -> inf
    assert stiffness_factor(10 ** 308) == 1.0
    assert stiffness_factor(2 ** 27) == pytest.approx(1 + 1.5 / 2 ** 27, rel=1e-15)
    assert stiffness_factor(5) == 66 / 50
