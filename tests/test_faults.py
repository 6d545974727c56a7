"""Fault injection (issues 19 and 21): the system failing underneath, hostile inputs.

Each case asserts the CLI contract: one stderr line naming the path, value or
size; exit code 1 for a system failure, 2 for an input problem (refused before
any computation); no traceback; nothing left behind (temporary files
included); an existing output untouched.
"""

from __future__ import annotations

import contextlib
import errno
import os
import random
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from beamavc.cli import main

ENV = {**os.environ, "PYTHONWARNINGS": ""}


@pytest.fixture
def core_steps_only(monkeypatch):
    """reproduce without its optional (slow) steps."""
    monkeypatch.setattr("beamavc.paper.reproduce._optional_steps", lambda: [])


def _wait_for_main(p: subprocess.Popen, timeout: float = 60) -> None:
    """Until the child has reached ``main()`` (its SIGTERM handler is installed)."""
    deadline = time.time() + timeout
    while time.time() < deadline and p.poll() is None:
        try:
            for line in Path(f"/proc/{p.pid}/status").read_text().splitlines():
                if line.startswith("SigCgt:") and int(line.split()[1], 16) & (1 << 14):
                    return
        except OSError:
            return
        time.sleep(0.02)


def _one_line(err: str) -> str:
    """The one error line of ``err`` (model-validity warnings before it are allowed)."""
    lines = [x for x in err.strip().splitlines() if ": warning: " not in x]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _cli(*args, env=None, stdout=subprocess.PIPE, timeout=120, cwd=None):
    return subprocess.run([sys.executable, "-m", "beamavc", *args], stdout=stdout,
                          stderr=subprocess.PIPE, text=True, timeout=timeout, cwd=cwd,
                          env={**ENV, **(env or {})}, check=False)


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


# ------------------------------------------------------------------ folders that hold no files
@pytest.mark.parametrize("argv", [
    ["modes", "--csv", "/proc/beamavc-x.csv"],
    ["frf", "--plot", "/proc/beamavc-x.png"],
    ["simulate", "--csv", "/proc/beamavc-x.csv", "--duration", "0.01"],
    ["reproduce", "--out", "/proc/beamavc-nope", "-q"],
])
def test_folder_that_cannot_hold_files_is_one_line_exit_1(argv, capsys):
    if not Path("/proc/self").exists():
        pytest.skip("no /proc")
    assert main(argv) == 1
    line = _one_line(capsys.readouterr().err)
    assert argv[2] in line and "cannot" in line


def test_reproduce_into_a_file_says_it_is_a_file(tmp_path, capsys):
    f = tmp_path / "FILE"
    f.write_text("x")
    assert main(["reproduce", "--out", str(f / "sub"), "-q"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert str(f) in line and "is a file" in line


# ------------------------------------------------------------------ a full disk
@pytest.fixture
def small_fs(tmp_path):
    """A 256 kB tmpfs (root) or None."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)],
                       capture_output=True, check=False)
    if r.returncode != 0:
        yield None
        return
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_simulate_csv_on_a_full_file_system(small_fs, tmp_path, monkeypatch, capsys):
    if small_fs is None:  # no mount: the same failure injected into the write
        small_fs = tmp_path
        real = os.fdopen

        def failing_fdopen(fd, *a, **k):
            fh = real(fd, *a, **k)
            write = fh.write

            def w(text):
                if fh.tell() > 100_000:
                    raise OSError(errno.ENOSPC, "No space left on device")
                return write(text)

            fh.write = w
            return fh

        monkeypatch.setattr("beamavc.io.files.os.fdopen", failing_fdopen)
    out = small_fs / "run.csv"
    out.write_text("old\n")
    out.chmod(0o600)
    assert main(["simulate", "--duration", "0.5", "--csv", str(out), "--force"]) == 1
    line = _one_line(capsys.readouterr().err)
    assert str(out) in line and "no space left" in line.lower()
    assert out.read_text() == "old\n" and _hidden(small_fs) == []


def test_replace_failing_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch, capsys):
    out = tmp_path / "m.csv"
    out.write_text("old\n")

    def no_space(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("beamavc.io.files.os.replace", no_space)
    assert main(["modes", "--csv", str(out), "--force"]) == 1
    assert str(out) in _one_line(capsys.readouterr().err)
    assert out.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full")
def test_full_stdout_is_one_line_exit_1():
    with open("/dev/full", "w") as full:
        r = _cli("modes", "--json", stdout=full)
    assert r.returncode == 1
    assert "standard output" in _one_line(r.stderr)


def test_closed_stdout_is_one_line_exit_1():
    r = subprocess.run(f"{sys.executable} -m beamavc modes >&-", shell=True, text=True,
                       capture_output=True, env=ENV, timeout=60, check=False)
    assert r.returncode == 1 and "standard output is closed" in _one_line(r.stderr)


# ------------------------------------------------------------------ output policy
@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full")
def test_force_never_replaces_a_device():
    st = os.stat("/dev/full")
    assert main(["modes", "--csv", "/dev/full", "--force"]) == 2
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode) and os.stat("/dev/full").st_rdev == \
        st.st_rdev


def test_force_never_replaces_a_fifo(tmp_path, capsys):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    assert main(["modes", "--csv", str(fifo), "--force"]) == 2
    assert "FIFO" in _one_line(capsys.readouterr().err)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_dangling_symlink_counts_as_existing(tmp_path, capsys):
    link = tmp_path / "out.csv"
    link.symlink_to(tmp_path / "nowhere.csv")
    assert main(["modes", "--csv", str(link)]) == 2
    assert "exists" in _one_line(capsys.readouterr().err)
    assert link.is_symlink() and not (tmp_path / "nowhere.csv").exists()


def test_replaced_file_keeps_its_mode(tmp_path):
    out = tmp_path / "m.csv"
    out.write_text("old\n")
    out.chmod(0o600)
    assert main(["modes", "--csv", str(out), "--force"]) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o600 and out.read_text().startswith("mode")


@pytest.mark.parametrize("command", ["frf", "simulate", "rlocus", "convergence", "placement"])
def test_every_output_is_checked_before_the_first_is_written(command, tmp_path, capsys):
    a = tmp_path / "a.csv"
    extra = ["--duration", "0.01"] if command == "simulate" else []
    assert main([command, *extra, "--csv", str(a), "--plot", str(tmp_path / "b.txt")]) == 2
    assert ".png, .svg or .pdf" in _one_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


def test_two_outputs_naming_one_file_are_refused(tmp_path, capsys):
    p = tmp_path / "x.svg"
    assert main(["frf", "--csv", str(p), "--plot", str(p)]) == 2
    assert "same file" in _one_line(capsys.readouterr().err) and not p.exists()


def test_force_from_a_study_file_is_refused(tmp_path, capsys):
    victim = tmp_path / "victim.csv"
    victim.write_text("precious\n")
    study = tmp_path / "s.toml"
    study.write_text(f'[output]\ncsv = "{victim}"\nforce = true\n')
    assert main(["modes", "--config", str(study)]) == 2
    assert "--force" in _one_line(capsys.readouterr().err)
    assert victim.read_text() == "precious\n"


def test_stale_reproduce_folders_of_dead_runs_are_cleaned(tmp_path, core_steps_only):
    from beamavc.io.files import MARKER

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    stale, live, foreign = (tmp_path / ".res.aaaa1111", tmp_path / ".res.bbbb2222",
                            tmp_path / ".res.cccc3333")
    for d, pid in ((stale, dead), (live, str(os.getpid())), (foreign, None)):
        d.mkdir()
        (d / "table_1.csv").write_text("x")
        if pid is not None:
            (d / MARKER).write_text(pid + "\n")
    assert main(["reproduce", "--out", str(tmp_path / "res"), "-q"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [".res.bbbb2222", ".res.cccc3333", "res"]   # only the dead run's went
    assert not (tmp_path / "res" / MARKER).exists()


def test_reproduce_twice_is_byte_identical(tmp_path, monkeypatch):
    from beamavc.paper import steps as _reproduce_steps

    # the core steps and Fig. 7 (a figure as PNG and SVG): every kind of file, fast
    monkeypatch.setattr("beamavc.paper.reproduce._optional_steps", lambda: [
        ("Fig. 7", _reproduce_steps.step_figure_7)])
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    for name in ("a", "b"):
        assert main(["reproduce", "--out", str(tmp_path / name), "-q"]) == 0
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert files == sorted(p.name for p in (tmp_path / "b").iterdir())
    assert "results.json" in files and any(f.endswith(".svg") for f in files) \
        and any(f.endswith(".csv") for f in files)
    for f in files:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f


# ------------------------------------------------------------------ study files
def _fifo(tmp_path):
    p = tmp_path / "study.toml"
    os.mkfifo(p)
    return str(p)


@pytest.mark.parametrize("make, word", [
    (lambda t: "/dev/zero", "device"),
    (lambda t: "/dev/urandom", "device"),
    (_fifo, "FIFO"),
    (lambda t: str(t), "folder"),
])
def test_study_file_that_is_not_a_regular_file_is_refused_without_reading(make, word,
                                                                          tmp_path, capsys):
    path = make(tmp_path)
    if path.startswith("/dev/") and not Path(path).exists():
        pytest.skip(f"no {path}")
    t0 = time.perf_counter()
    assert main(["modes", "--config", path]) == 2
    assert word in _one_line(capsys.readouterr().err)
    assert time.perf_counter() - t0 < 10


@pytest.mark.parametrize("text, word", [
    ("a = " + "[" * 50_000 + "]" * 50_000, "nested"),
    ("a = " + "[" * 30 + "]" * 30, "nested"),
    ("[model]\n" + "x = { y = { z = { w = { v = { u = { t = { s = { r = 1 } } } } } } } }\n",
     "nested"),
    ("# padding\n" * 200_000, "bytes"),
])
def test_pathological_study_file_contents(text, word, tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(text)
    assert main(["modes", "--config", str(f)]) == 2
    assert word in _one_line(capsys.readouterr().err)


def test_huge_value_is_truncated_in_the_message(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text('[beam]\nlength = "' + "x" * 200_000 + '"\n[' + "y" * 100_000 + "]\n")
    assert main(["modes", "--config", str(f)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert len(line) < 400 and "characters" in line


# ------------------------------------------------------------------ memory limits
@pytest.mark.parametrize("argv, word", [
    (["modes", "-N", "3000", "--count", "3000"], "dense eigen-solve of 3000"),
    # the modal FRF of all modes takes the banded solve (O(N) memory per mode) up to
    # 30,000 elements; beyond, the dense estimate answers
    (["frf", "-N", "40000"], "dense eigen-solve of 40000"),
    (["simulate", "--duration", "1000", "--sample-rate", "10000"], "simulation record"),
    (["modes", "-N", "1000000000"], "n_elements = 1000000000"),
    (["placement", "--elements", "99999999999999999999"], "beyond any machine"),
])
def test_memory_estimate_refuses_before_allocating(argv, word, monkeypatch, capsys):
    monkeypatch.setenv("BEAMAVC_MEMORY_LIMIT", "200M")
    t0 = time.perf_counter()
    assert main(argv) == 2
    line = _one_line(capsys.readouterr().err)
    assert word in line and "iB" in line
    assert time.perf_counter() - t0 < 20


def test_memory_limit_from_the_machine_and_the_override(monkeypatch):
    from beamavc import _memory

    monkeypatch.delenv(_memory.ENV_LIMIT, raising=False)
    avail, source = _memory.available_bytes()
    assert avail > 0 and source in ("cgroup limit", "available memory", "unknown")
    monkeypatch.setenv(_memory.ENV_LIMIT, "1.5GiB")
    assert _memory.available_bytes() == (int(1.5 * 2 ** 30), _memory.ENV_LIMIT)
    monkeypatch.setenv(_memory.ENV_LIMIT, "lots")
    with pytest.raises(ValueError, match="BEAMAVC_MEMORY_LIMIT must be a size"):
        _memory.available_bytes()
    # 100000 dofs dense: 6 arrays of 8e10 bytes (the 74.5 GiB of one array, issue 19)
    assert _memory.estimate_dense_eigen(100_000) == pytest.approx(6 * 8e10)


def test_api_counts_are_bounded(monkeypatch):
    from beamavc import LumpedBeam
    from beamavc._memory import ResourceError
    from beamavc.control.analysis.margins import critical_gain
    from beamavc.lti.frf import frequency_response

    monkeypatch.setenv("BEAMAVC_MEMORY_LIMIT", "50M")
    with pytest.raises(ResourceError, match="n_elements = 1000000000000"):
        LumpedBeam(n_elements=10 ** 12)
    with pytest.raises(ResourceError, match="1000000 delay samples"):
        critical_gain(LumpedBeam(), sample_time=1e-4, delay_samples=10 ** 6)
    with pytest.raises(ResourceError, match="omega.size = 1000000"):
        frequency_response(LumpedBeam(), omega=np.zeros(10 ** 6))
    assert issubclass(ResourceError, ValueError)


# ------------------------------------------------------------------ extreme values, types
@pytest.mark.parametrize("argv, word", [
    (["modes", "--length=1e308"], "length"),
    (["modes", "--length=1e-320"], "length"),
    (["modes", "--thickness=5e-324"], "thickness"),
    (["modes", "--youngs-modulus", "1e-320"], "youngs_modulus"),
    (["modes", "--width", "1e99"], "flexural rigidity"),
    (["simulate", "--duration=1e308"], "samples"),
    (["simulate", "--sample-time=1e308"], "--sample-time"),
    (["margin", "--sample-time=1e300"], "--sample-time"),
    (["simulate", "--sample-rate=1e-300"], "samples"),
])
def test_finite_but_extreme_values_are_input_errors(argv, word, capsys):
    assert main(argv) == 2
    assert word in _one_line(capsys.readouterr().err)


def test_wrong_types_at_the_api_name_the_parameter():
    from beamavc import LumpedBeam
    from beamavc.control import FeedbackLoop
    from beamavc.control.analysis.margins import critical_gain
    from beamavc.lti.frf import frequency_response

    m = LumpedBeam()
    for bad in ("beam", None, 7.0):
        with pytest.raises(TypeError, match="model must be a structural model"):
            frequency_response(bad)
    with pytest.raises(TypeError, match="model must be a structural model"):
        FeedbackLoop("m", 7.0)
    with pytest.raises(ValueError, match="omega must be an array"):
        frequency_response(m, omega="abc")
    with pytest.raises(ValueError, match="omega must be an array"):
        frequency_response(m, omega=[1.0, "x"])
    with pytest.raises(ValueError, match="sample_time must be a sample time"):
        critical_gain(m, sample_time=1e300)


@pytest.mark.parametrize("value", ["abc", "99999999999999999999", "-1", "1e3"])
def test_source_date_epoch_checked_before_numpy(value):
    code = ("import os, sys\nfrom beamavc.cli import main\nrc = main(['modes', '--json'])\n"
            "sys.exit(rc * 10 + ('numpy' in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={**ENV, "SOURCE_DATE_EPOCH": value}, timeout=60, check=False)
    assert r.returncode == 20, r.stderr          # exit 2, numpy never imported
    assert "SOURCE_DATE_EPOCH must be an integer" in _one_line(r.stderr)


@pytest.mark.parametrize("argv, word", [
    (["--undamped", "--alpha", "0.5"], "--alpha"),
    (["--damping-ratio", "0.1", "--alpha", "0.2"], "--alpha"),
    (["--damping-ratio", "0.01", "--beta", "1e-5"], "--beta"),
    (["-N", "5", "--damping-ratio", *["0.1"] * 1001], "--damping-ratio"),
])
def test_cli_and_study_file_refuse_the_same_combinations(argv, word, tmp_path, capsys):
    assert main(["modes", *argv]) == 2
    assert word in _one_line(capsys.readouterr().err)
    # the same study as a file: refused by the same validation
    from beamavc.cli import _options, build_parser
    from beamavc.cli import _subparsers as subs

    parser = subs(build_parser())["modes"]
    args = parser.parse_args(argv)
    with pytest.raises(ValueError):
        _options.check_study_options(args, parser, argv)


@pytest.mark.parametrize("command, argv, word", [
    ("frf", ["--model", "fe", "--mass-model", "concentrated"], "--mass-model"),
    ("rlocus", ["--gain", "-1"], "--gain"),     # margin --gain takes negative gains (issue 15)
    ("simulate", ["--gain", "0", "-5"], "--gain"),
])
def test_cli_refuses_what_the_study_file_refuses(command, argv, word, tmp_path, capsys):
    assert main([command, *argv]) == 2
    assert word in _one_line(capsys.readouterr().err)


def test_study_file_refuses_them_too(tmp_path, capsys):
    for text, word in (('[damping]\nkind = "none"\nalpha = 0.5\n', "damping.alpha"),
                       ('[model]\nkind = "fe"\nmass_model = "concentrated"\n',
                        "model.mass_model"),
                       ("[controller]\ngain = -1\n", "controller.gain")):
        f = tmp_path / "s.toml"
        f.write_text(text)
        assert main(["frf", "--config", str(f)]) == 2
        assert word in _one_line(capsys.readouterr().err)


# ------------------------------------------------------------------ sweeps
SWEEP = """
[sweep]
study = "stability"
[sweep.grid]
"controller.gain" = {{ start = 0.0, stop = 10.0, num = {num} }}
"""


def _sweep_file(tmp_path, num=60) -> Path:
    f = tmp_path / "sweep.toml"
    f.write_text(SWEEP.format(num=num))
    return f


def _rows(path: Path) -> list[str]:
    lines = path.read_text().splitlines()
    return [lines[0]] + sorted(lines[1:])


def _same_rows(got: list[str], want: list[str]) -> None:
    """The same header and points, each once, with the same values: text fields equal,
    numbers to 1e-10 (a point evaluated in another batch of the vectorised sweep may
    differ in its last bits)."""
    assert got[0] == want[0] and len(got) == len(want)
    for a, b in zip(got[1:], want[1:]):
        fa, fb = a.split(","), b.split(",")
        assert len(fa) == len(fb) and fa[:3] == fb[:3], (a, b)     # sweep id, point, sample
        for x, y in zip(fa, fb):
            try:
                assert float(x) == pytest.approx(float(y), rel=1e-10, abs=1e-13), (a, b)
            except ValueError:
                assert x == y, (a, b)


@pytest.fixture(scope="module")
def reference_rows(tmp_path_factory):
    t = tmp_path_factory.mktemp("ref")
    out = t / "ref.csv"
    assert main(["sweep", str(_sweep_file(t)), "--csv", str(out), "-j", "0", "-q"]) == 0
    return _rows(out)


def test_resume_validates_and_deduplicates(tmp_path, reference_rows):
    out = tmp_path / "r.csv"
    body = reference_rows[1:]
    spliced = body[30][: len(body[30]) // 2] + body[31]       # two writers interleaved
    out.write_text("\n".join([reference_rows[0], *body[:25], *body[5:15], spliced,
                              body[40], body[40], body[2][:10]]) + "\n")
    assert main(["sweep", str(_sweep_file(tmp_path)), "--csv", str(out), "-j", "0",
                 "-q"]) == 0
    _same_rows(_rows(out), reference_rows)


_HOLD = """
import sys, time
from pathlib import Path
from beamavc.analyses.sweep.store import lock_output
release = lock_output(Path(sys.argv[1]))
print("locked", flush=True)
time.sleep(60)
"""


def test_second_sweep_on_the_same_csv_gets_a_clear_message(tmp_path, reference_rows):
    out = tmp_path / "c.csv"
    out.write_text("\n".join(reference_rows[:11]) + "\n")
    before = out.read_bytes()
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(out)], stdout=subprocess.PIPE,
                              text=True, env=ENV)
    try:
        assert holder.stdout.readline().strip() == "locked"
        r = _cli("sweep", str(_sweep_file(tmp_path)), "--csv", str(out), "-j", "0", "-q")
        assert r.returncode == 1
        assert "being written by another sweep" in _one_line(r.stderr)
        assert out.read_bytes() == before
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()
    # the holder died (kill -9): its lock went with it; the resume completes the file
    assert main(["sweep", str(_sweep_file(tmp_path)), "--csv", str(out), "-j", "0",
                 "-q"]) == 0
    _same_rows(_rows(out), reference_rows)


def test_two_concurrent_sweeps_never_splice(tmp_path, reference_rows):
    out = tmp_path / "two.csv"
    args = ["sweep", str(_sweep_file(tmp_path)), "--csv", str(out), "-j", "0", "-q"]
    procs = [subprocess.Popen([sys.executable, "-m", "beamavc", *args], env=ENV,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    for p in procs:
        p.stdout.close()
        p.stderr.close()
    codes = sorted(c for c, _ in results)
    assert codes in ([0, 0], [0, 1])          # the second waits its turn or is told to
    for c, err in results:
        if c == 1:
            assert "being written by another sweep" in _one_line(err)
    assert main(args) == 0                    # finish whatever the loser left
    _same_rows(_rows(out), reference_rows)


@pytest.mark.slow
def test_interrupted_sweep_resumes_to_exactly_the_uninterrupted_rows(tmp_path,
                                                                    reference_rows):
    rng = random.Random(19)
    out = tmp_path / "i.csv"
    args = ["sweep", str(_sweep_file(tmp_path)), "--csv", str(out), "-j", "0", "-q",
            "--chunk-size", "3"]
    for sig in (signal.SIGINT, signal.SIGTERM):
        p = subprocess.Popen([sys.executable, "-m", "beamavc", *args], env=ENV,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        _wait_for_main(p)
        time.sleep(rng.uniform(0.0, 1.5))
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
        assert p.returncode in (0, 130) and "Traceback" not in err
    assert main(args) == 0
    _same_rows(_rows(out), reference_rows)
    assert not (tmp_path / ".i.csv.lock").exists()


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc")
def test_workers_die_with_the_parent(tmp_path):
    out = tmp_path / "w.csv"
    f = _sweep_file(tmp_path, num=4000)   # critical_gain: on worker processes (stability: threads)
    f.write_text(f.read_text().replace('"stability"', '"critical_gain"'))
    p = subprocess.Popen([sys.executable, "-m", "beamavc", "sweep",
                          str(f), "--csv", str(out), "-j", "2",
                          "-q"], env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 60
        workers: list[int] = []
        while time.time() < deadline and len(workers) < 2:
            time.sleep(0.2)
            workers = [c for c in _children(p.pid)
                       if "spawn_main" in Path(f"/proc/{c}/cmdline").read_text(errors="replace")
                       ] if p.poll() is None else []
        assert workers, "no worker started"
    finally:
        p.kill()
        p.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(Path(f"/proc/{w}").exists()
                                         and "Z" not in _state(w) for w in workers):
        time.sleep(0.2)
    assert not [w for w in workers if Path(f"/proc/{w}").exists() and "Z" not in _state(w)]


def _state(pid: int) -> str:
    with contextlib.suppress(OSError):
        return Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1][:1]
    return "Z"


def test_sweep_option_errors_are_one_line(tmp_path, monkeypatch, capsys):
    f = _sweep_file(tmp_path)
    assert main(["sweep", str(f), "--csv", ""]) == 2
    assert "--csv" in _one_line(capsys.readouterr().err)
    assert main(["sweep", str(f), "-q", "--scheduler", "bogus://x"]) == 2
    assert "--scheduler 'bogus://x'" in _one_line(capsys.readouterr().err)
    monkeypatch.setitem(sys.modules, "distributed", None)     # as on a machine without dask
    assert main(["sweep", str(f), "-q", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    err = _one_line(capsys.readouterr().err)
    assert "--scheduler 'tcp://127.0.0.1:1'" in err and "beamavc[dask]" in err
    assert list(tmp_path.iterdir()) == [f]


@pytest.mark.needs("distributed")
def test_unreachable_scheduler_is_one_line_exit_1(tmp_path, monkeypatch, capsys):
    from beamavc.analyses.sweep import executors

    f = _sweep_file(tmp_path)
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT", 1)
    t0 = time.perf_counter()
    assert main(["sweep", str(f), "-q", "--scheduler", "tcp://127.0.0.1:1"]) == 1
    assert "--scheduler 'tcp://127.0.0.1:1'" in _one_line(capsys.readouterr().err)
    assert time.perf_counter() - t0 < 30
    assert list(tmp_path.iterdir()) == [f]


# ------------------------------------------------------------------ interruptions
@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_reproduce_interrupted_at_a_random_point_leaves_nothing(tmp_path, sig):
    delay = random.Random(int(sig)).uniform(0.0, 4.0)
    p = subprocess.Popen([sys.executable, "-m", "beamavc", "reproduce", "--out",
                          str(tmp_path / "res"), "-q"], env=ENV, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    _wait_for_main(p)
    time.sleep(delay)
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert "Traceback" not in err
    left = sorted(x.name for x in tmp_path.iterdir())
    if p.returncode == 130:
        assert left == [] and err.strip() == "beamavc reproduce: interrupted"
    else:  # finished before the signal: whole
        assert p.returncode == 0 and left == ["res"], err


@pytest.mark.slow
def test_reproduce_killed_hard_is_cleaned_by_the_next_run(tmp_path, core_steps_only):
    p = subprocess.Popen([sys.executable, "-m", "beamavc", "reproduce", "--out",
                          str(tmp_path / "res"), "-q"], env=ENV, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    deadline = time.time() + 90
    while time.time() < deadline and not any(x.name.startswith(".res.")
                                             for x in tmp_path.iterdir()):
        if p.poll() is not None:
            break
        time.sleep(0.05)
    p.kill()
    p.wait()
    assert main(["reproduce", "--out", str(tmp_path / "res2"), "-q"]) == 0
    # the next run cleans only the folders of ITS destination name
    assert main(["reproduce", "--out", str(tmp_path / "res"), "-q", "--force"]) == 0
    assert sorted(x.name for x in tmp_path.iterdir()) == ["res", "res2"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_simulate_csv_interrupted_leaves_no_file(tmp_path, sig):
    out = tmp_path / "long.csv"
    p = subprocess.Popen([sys.executable, "-m", "beamavc", "simulate", "--duration", "200",
                          "--sample-rate", "20000", "--csv", str(out)], env=ENV,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _wait_for_main(p)
    time.sleep(random.Random(int(sig) + 1).uniform(0.0, 3.0))
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130 and err.strip().endswith("beamavc simulate: interrupted"), err
    assert list(tmp_path.iterdir()) == []


def test_out_of_memory_while_computing_is_one_line_exit_1(monkeypatch, capsys):
    from beamavc.models.lumped import LumpedBeam

    def no_memory(self, *a, **k):
        raise MemoryError("Unable to allocate 74.5 GiB for an array")

    monkeypatch.setattr(LumpedBeam, "modes", no_memory)
    assert main(["modes"]) == 1
    line = _one_line(capsys.readouterr().err)
    assert "out of memory" in line and "74.5 GiB" in line



def test_a_small_estimate_skips_the_machine_probe_but_not_the_users_limit(monkeypatch):
    # reading the cgroup and /proc limits costs more than a small analysis: estimates up
    # to UNCHECKED_BYTES pass without it; a BEAMAVC_MEMORY_LIMIT still applies to them
    from beamavc import _memory

    def probe():
        raise AssertionError("the machine's limits were read for a small estimate")

    monkeypatch.delenv(_memory.ENV_LIMIT, raising=False)
    monkeypatch.setattr(_memory, "memory_limit", probe)
    assert _memory.check_memory("a small solve", 1e6) == 1e6
    with pytest.raises(AssertionError, match="machine's limits"):
        _memory.check_memory("a big solve", 2.0 * _memory.UNCHECKED_BYTES)
    monkeypatch.undo()
    monkeypatch.setenv(_memory.ENV_LIMIT, "1K")
    with pytest.raises(_memory.ResourceError, match="more than the 1000 B usable"):
        _memory.check_memory("a small solve", 4096.0)
