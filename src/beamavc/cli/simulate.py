"""``beamavc simulate``: release test / forced response, open or closed loop (section 4, Fig. 7)."""

from __future__ import annotations

from ._options import (
    add_model_options,
    add_output_options,
    add_quantity_option,
    add_transducer_options,
    check_gain_option,
    check_outputs,
    format_table,
    is_mimo,
    model_from_args,
    print_json,
    quantity_option,
    siso_transducers,
    strut_law,
    write_csv,
)
from ._study import add_law_options, loop_from_study
from ._table import add_option


def register(sub) -> None:
    p = sub.add_parser(
        "simulate", help="time response: release test, decay, disturbances (Fig. 7)",
        description="Time response of the beam, simulated exactly (modal coordinates and "
                    "matrix exponentials, no ODE solver), open loop or with velocity "
                    "feedback F_q = -T_D v_r (or PD with --kp, or any --law) from a sensor "
                    "at node r to an actuator at node q. Default: the release test of eq. "
                    "26 (static deflection under a 10 N downward tip force, released from rest), "
                    "actuator at node 1, velocity sensor at the tip. Several --gain values "
                    "give one run each (as in Fig. 7). The settling time is the time after "
                    "which |y_N| stays within 5 % of |y_N(0)|. With piezoelectric patches "
                    "(--actuator-patch/--sensor-patch) or [[transducer]] names of --config "
                    "the loop acts on the beam with its transducers (gain in their units, "
                    "e.g. V s/C) and the sensor's signal is added to the outputs.")
    add_model_options(p)
    g = p.add_argument_group("loop")
    add_option(g, "loop.actuator",
               help="node of the actuator force, 1..N, or the name of a [[transducer]] "
                    "of the --config file; default 1 (next to the clamp); a comma list "
                    "(or the option repeated) is a MIMO loop")
    add_option(g, "loop.sensor",
               help="node of the sensor, 1..N, or a [[transducer]] name; default N (the "
                    "free end); a comma list for a MIMO loop (default: the actuators)")
    add_quantity_option(g, "sensor quantity (Table 3)")
    add_transducer_options(g)
    add_law_options(g)
    add_option(g, "controller.gain", type="gain_list", nargs="+", default=[0.0],
               help="derivative time constant(s) T_D [N s/m; with transducers in their "
                        "units, e.g. V s/C]; 0 = AVC off (default); several values give one "
                        "run each; MIMO loops: each value one gain for every channel or a "
                        "comma list G1,G2,... (decentralised)")
    add_option(g, "controller.kp", metavar="X",
               help="proportional gain k_P [N/m] of the PD controller (Fig. 8); default 0")
    add_option(g, "sampling.sample_time", metavar="TS",
               help="digital controller period Ts [s] (ZOH); Ts * sample-rate must be an "
                    "integer; default analogue")
    add_option(g, "sampling.delay_samples",
               help="computation delay [samples] of the digital controller; default 0")
    a = p.add_argument_group("actuator and sensor beyond the ideal force source")
    a.add_argument("--saturation", type=float, default=None, metavar="N",
                   help="actuator force limit [N] (nonlinear: RK4 path)")
    a.add_argument("--actuator-time-constant", type=float, default=0.0, metavar="S",
                   help="first-order actuator lag tau [s]; default 0 (ideal)")
    a.add_argument("--hysteresis", default=None, metavar="ALPHA,BETA,GAMMA[,N]",
                   help="Bouc-Wen actuator hysteresis (needs --actuator-time-constant)")
    a.add_argument("--sensor-noise", type=float, default=0.0, metavar="SIGMA",
                   help="std of white noise added to the sensor signal; default 0")
    add_option(a, "simulation.seed", flags=("--noise-seed",), dest="noise_seed",
               help="seed of the sensor noise; default 0")
    s = p.add_argument_group("simulation")
    add_option(s, "simulation.duration")
    add_option(s, "simulation.sample_rate",
               help="output sample rate [Hz]; samples at t = k / rate; default 10000")
    s.add_argument("--initial", default="release", metavar="{release,rest,mode:K}",
                   help="initial state: the release test of eq. 26 (default), at rest, or "
                        "mode K scaled to the release tip deflection")
    add_option(s, "simulation.tip_force",
               help="downward static tip force of the release test [N]; default 10 (eq. 26)")
    s.add_argument("--disturbance", action="append", default=[],
                   metavar="KIND:NODE[:KEY=VAL,...]",
                   help="external force, repeatable: impulse:NODE[:magnitude=NS,time=S], "
                        "step:NODE[:amplitude=N,time=S], harmonic:NODE[:amplitude=N,"
                        "frequency_hz=F,phase=RAD,start=S,stop=S], chirp:NODE[:amplitude=N,"
                        "f0_hz=F,f1_hz=F,sweep_time=S], random:NODE[:rms=N,bandwidth_hz=F,"
                        "seed=K], gravity")
    s.add_argument("--gravity", action="store_true",
                   help="add the beam's weight and start from its static equilibrium")
    add_output_options(p, csv=True, plot=True)
    p.set_defaults(run=run)


def _initial(model, args):
    from ..simulation import mode_state, release_state, rest_state

    text = str(args.initial).strip().lower()
    if text == "release":
        return release_state(model, args.tip_force)
    if text == "rest":
        return rest_state(model)
    if text.startswith("mode:"):
        n_modes = model.modes().count
        try:
            k = int(text[5:])
        except ValueError:
            raise ValueError(f"--initial mode:K needs an integer K in 1..{n_modes}, got "
                             f"{args.initial!r}") from None
        if not 1 <= k <= n_modes:
            raise ValueError(f"--initial mode:K needs K in 1..{n_modes} (the model's modes), "
                             f"got {args.initial!r}")
        tip = release_state(model, args.tip_force).tip_displacement
        return mode_state(model, k, tip if tip != 0 else -1e-3)
    raise ValueError(f"--initial must be 'release', 'rest' or 'mode:K', got {args.initial!r}")


def _actuator(args):
    from .._validation import check_nonnegative, check_positive
    from ..simulation import Actuator, BoucWen

    sat = None if args.saturation is None else check_positive("--saturation",
                                                                args.saturation, "N")
    tau = check_nonnegative("--actuator-time-constant", args.actuator_time_constant, "s")

    hy = None
    if args.hysteresis is not None:
        try:
            vals = [float(v) for v in str(args.hysteresis).split(",")]
        except ValueError:
            raise ValueError(f"--hysteresis must be ALPHA,BETA,GAMMA[,N], got "
                             f"{args.hysteresis!r}") from None
        if len(vals) not in (3, 4):
            raise ValueError(f"--hysteresis must be ALPHA,BETA,GAMMA[,N], got "
                             f"{args.hysteresis!r}")
        try:
            hy = BoucWen(*vals)
        except ValueError as exc:
            raise ValueError(f"--hysteresis: {exc}") from None
        if tau == 0.0:
            raise ValueError("--hysteresis needs an actuator lag: --actuator-time-constant "
                             "must be > 0 s")
    if sat is None and tau == 0.0 and hy is None:
        return None
    return Actuator(sat, tau, hy)


#: the table's symbol of the actuator input (the command: a strut's free elongation, ...)
_INPUT_SYMBOL = {"force": "F", "moment": "M", "voltage": "V", "charge": "Q",
                 "elongation": "delta"}


def _run_options(args, model):
    """The run's options, each checked in its option's words (a namespace); the
    channels of a MIMO loop are checked where the loop is built."""
    from types import SimpleNamespace

    from .._validation import (
        check_choice,
        check_finite,
        check_int,
        check_node,
        check_nonnegative,
        check_positive,
        check_sample_period,
    )
    from ..lti.statespace import QUANTITIES

    n = model.n_nodes
    mimo = is_mimo(args)
    actuator, sensor = (None, None) if mimo else siso_transducers(args, model)
    if isinstance(actuator, int):
        check_node("--actuator", actuator, n)
    if sensor is None and not mimo:
        sensor = n
    elif isinstance(sensor, int):
        check_node("--sensor", sensor, n)
    transducers = mimo or not (isinstance(actuator, int) and isinstance(sensor, int))
    sensor_type = check_choice(quantity_option(args), args.quantity, QUANTITIES)
    gains = [g if isinstance(g, list) or mimo else check_gain_option("--gain", g)
             for g in args.gain]
    kp = check_finite("--kp", args.kp)
    duration = check_positive("--duration", args.duration, "s")
    rate = check_positive("--sample-rate", args.sample_rate, "Hz")
    ts = None if args.sample_time is None else check_sample_period("--sample-time",
                                                                 args.sample_time)
    if ts is not None:
        from ..simulation.core import output_steps_per_sample

        output_steps_per_sample(ts, 1.0 / rate, what="--sample-time * --sample-rate")
    delay = check_int("--delay-samples", args.delay_samples, 0)
    if delay and ts is None:
        raise ValueError(f"--delay-samples {delay} needs --sample-time")
    check_finite("--tip-force", args.tip_force)
    sigma = check_nonnegative("--sensor-noise", args.sensor_noise)
    seed = check_int("--noise-seed", args.noise_seed, 0)
    if args.csv and len(gains) != 1:
        raise ValueError(f"--csv writes one run: give exactly one --gain value, got "
                         f"{len(gains)} (run once per gain)")

    return SimpleNamespace(actuator=actuator, sensor=sensor, transducers=transducers,
                           quantity=sensor_type, gains=gains, kp=kp, duration=duration,
                           rate=rate, ts=ts, delay=delay, sigma=sigma, seed=seed, mimo=mimo)


def compute(args):
    """Validate everything, run one simulation per gain; return (model, results, data).

    One path for a SISO and a MIMO loop (several --actuator/--sensor channels: each
    run adds ``gain``, ``gain_matrix`` and the per-channel ``peak_force``,
    ``rms_force``, ``peak_sensor``; the data adds ``mimo``, the channels and
    ``csv_columns``).
    """
    import numpy as np

    from .. import __version__
    from ..metrics import response_summary
    from ..models.guards import check_sample_time
    from ..simulation import parse_disturbance, participation_candidates, simulate

    model = model_from_args(args)
    o = _run_options(args, model)
    law = vars(args).get("law", "velocity")

    def make_loop(td):        # THE loop of the options: through the Study (cli._study)
        if law == "velocity" and not o.mimo:
            strut_law(o.sensor, o.kp, td, o.quantity)     # its refusals, in option words
        if td == 0.0 and o.kp == 0.0 and not o.transducers and law == "velocity":
            return None      # AVC off; transducers stay bonded to the beam (gain 0 loop)
        return loop_from_study(args, model, td)

    first = make_loop(o.gains[0])        # a transducer the loop cannot use: before any run
    structure = first.structure if o.transducers else model   # with the patches' K and M
    dists = [parse_disturbance(d) for d in args.disturbance]
    for d in dists:
        d.check(structure, o.duration, o.rate)
    act = _actuator(args)
    if act is not None and o.mimo:
        raise ValueError(f"--saturation, --actuator-time-constant and --hysteresis model one "
                         f"actuator; the loop has {len(first.input_channels)} (several "
                         "--actuator channels)")
    ic = _initial(structure, args)
    from ..simulation.initial import static_load

    # a large model's row-only modes serve a release test of a node loop (simulate's
    # O(N^2) path): one all-mode solve with the rows of the load, the tip and the loop
    plain = not o.transducers and not o.mimo and o.ts is None and not dists \
        and not args.gravity and act is None and o.sigma == 0.0
    load = static_load(structure, ic) if plain else None
    rows = [] if first is None or load is None else \
        [structure.dof(first.actuator_node), structure.dof(first.sensor_node)]
    cands = participation_candidates(structure, ic.displacement, load=load, rows=rows)
    part = cands["amplitude"]                   # participation()'s default definition
    if o.ts is not None:       # the Nyquist guard (a warning) before the simulations run
        check_sample_time(o.ts, structure.modes())
    from ..models.guards import check_output_rate
    from ..models.modal import modes_with_rows

    # a record that aliases mode 2: say so (the frequencies only)
    check_output_rate(o.rate, structure.modes() if load is None else
                      modes_with_rows(structure, None, [structure.tip_dof] + rows))
    channel = first.plant.outputs[0] if o.transducers and not o.mimo else None
    results, runs = {}, []
    for i, td in enumerate(o.gains):
        loop = first if i == 0 else make_loop(td)
        res = simulate(model, o.duration, o.rate, initial=ic, controller=loop,
                       disturbances=dists, gravity=args.gravity,
                       sensor_noise=o.sigma, noise_seed=o.seed,
                       actuator_model=act)
        results[tuple(td) if isinstance(td, list) else td] = res
        on = td != 0.0 or o.kp != 0.0
        rec = {"gain_td": td, "kp": o.kp, "loop": "open (AVC off)" if not on else
               ("sampled" if o.ts else "analogue")}
        rec.update(response_summary(res))
        rec["participation_percent"] = part.tolist()
        rec["method"] = res.method
        rec["stop_time_s"] = res.stop_time_s
        rec["n_samples"] = res.n_samples
        if channel is not None:
            sig = np.asarray(res.sensor_signal)
            rec["sensor_peak"] = float(np.max(np.abs(sig))) if sig.size else 0.0
            rec["sensor_rms"] = float(np.sqrt(np.mean(sig ** 2))) if sig.size else 0.0
        if o.mimo:
            rec.update(_channel_record(loop, td, res))
        runs.append(rec)

    def name(t):
        return t if isinstance(t, int) else t.name

    data = {
        "runs": runs,
        "participation_percent": part.tolist(),
        "participation_definition": "|alpha_n| / sum |alpha_m|, alpha_n = v_n^T M y0 (eq. 27)",
        "participation_candidates_percent": {k: v.tolist() for k, v in cands.items()},
        "initial": ic.label,
        "actuator": list(first.channel_names[0]) if o.mimo else name(o.actuator),
        "sensor": list(first.channel_names[1]) if o.mimo else name(o.sensor),
        "sensor_type": o.quantity if first is None else first.quantity,
        "quantity": o.quantity,
        "sample_time_s": o.ts, "delay_samples": o.delay, "duration_s": o.duration,
        "sample_rate_hz": o.rate, "disturbances": list(args.disturbance),
        "gravity": bool(args.gravity),
        "model": structure.describe(), "beamavc_version": __version__,
    }
    if np.all(np.isnan(cands["norm"])):
        data["participation_note"] = ("'norm' needs every mode-shape row: not on the "
                                      "row-only modes of a large model (null)")
    if o.mimo:
        data.update(_channel_data(first))
    elif o.transducers:
        data["gain_unit"] = first.gain_split.gain_unit
        data["gain_name"] = first.gain_split.gain_name
        data["loop"] = first.describe()
        u = first.plant.inputs[0]
        data["actuator_input"] = {"name": u.name, "quantity": u.quantity, "unit": u.unit}
    if channel is not None:
        data["sensor_signal"] = {"name": channel.name, "quantity": channel.quantity,
                                 "unit": channel.unit,
                                 "csv_column": f"{channel.name} [{channel.unit}]"}
    return model, results, data


def _channel_record(loop, gain, res) -> dict:
    """The per-channel keys of a MIMO run: its K and each channel's peak and rms."""
    import numpy as np

    F = np.asarray(res.force).reshape(res.n_samples, -1)
    S = np.asarray(res.sensor_signal).reshape(res.n_samples, -1)
    return {"gain": gain, "gain_matrix": loop.scaled_controller().D.tolist(),
            "peak_tip_m": float(np.max(np.abs(res.tip_displacement))),
            "peak_force": [float(v) for v in np.max(np.abs(F), axis=0)],
            "rms_force": [float(v) for v in np.sqrt(np.mean(F ** 2, axis=0))],
            "peak_sensor": [float(v) for v in np.max(np.abs(S), axis=0)]}


def _channel_data(loop) -> dict:
    """The channels of a MIMO loop and the columns of its CSV."""
    outs, ins = loop.output_channels, loop.input_channels
    own = set(loop.channel_names[1])       # ' input': an actuator named as a sensor
    return {"mimo": True, "loop": loop.describe(),
            "actuator_channels": [{"name": c.name, "unit": c.unit} for c in ins],
            "sensor_channels": [{"name": c.name, "unit": c.unit} for c in outs],
            "csv_columns": (["time_s", "tip_displacement_m"]
                            + [f"{c.name} [{c.unit}]" for c in outs]
                            + [f"{c.name}{' input' if c.name in own else ''} [{c.unit}]"
                               for c in ins])}


def run(args) -> int:
    import math

    check_outputs(args, "csv", "plot")
    model, results, data = compute(args)
    if args.csv:
        _write_csv(args.csv, next(iter(results.values())), data)
    if args.plot:
        import matplotlib.pyplot as plt

        from ..plots import save_figure
        from ..plots.simulation import plot_decay

        axes = plot_decay(results, stacked=len(results) > 1)
        fig = axes[0].figure if hasattr(axes, "__len__") else axes.figure
        try:
            save_figure(fig, args.plot)
        finally:
            plt.close(fig)
    if args.json:
        print_json(data)
        return 0
    part = ", ".join(f"{p:.3g} %" for p in data["participation_percent"])
    def where(v, node, name):
        if isinstance(v, list):                   # MIMO: the channels
            return f"{name}s [{', '.join(v)}]"
        return f"{node} node {v}" if isinstance(v, int) else f"{name} {v!r}"

    unit = data.get("gain_unit", "N s/m")
    u = data.get("actuator_input", {}).get("unit", "N")    # force_N: the actuator input
    sym = _INPUT_SYMBOL.get(data.get("actuator_input", {}).get("quantity", "force"), "u")
    act = where(data["actuator"], "actuator", "actuator")
    print(f"{data['initial']}; N = {model.n_elements}; {act}, "
          f"{data['sensor_type']} {where(data['sensor'], 'sensor at', 'sensor')}; "
          f"{data['duration_s']:g} s at {data['sample_rate_hz']:g} Hz")
    print(f"modal participation (|alpha_n| / sum |alpha|, eq. 27): {part}")

    def fmt(x, spec):
        return "-" if x is None or math.isnan(x) else format(x, spec)

    rows = []
    for r in data["runs"]:
        g = r["gain_td"]                  # a MIMO run's decentralised gains: G1,G2
        rows.append([",".join(f"{v:g}" for v in g) if isinstance(g, list) else f"{g:g}",
                     "yes" if r["stable"] else "NO",
                     fmt(r["growth_rate_per_s"], ".4g"),
                     fmt(r["settling_time_s"], ".4g") if r["settling_time_s"] is not None
                     else f"> {data['duration_s']:g}",
                     fmt(r["log_decrement"], ".4g"), fmt(r["peak_force_N"], ".4g"),
                     fmt(r["rms_force_N"], ".4g"),
                     f"stopped at {r['stop_time_s']:.4g} s (|y| > beam length)"
                     if r["diverged"] else ""])
    gname = "g" if data.get("gain_name") == "g" else "T_D"
    print(format_table([f"{gname} [{unit}]", "stable", "growth [1/s]", "settling 5% [s]",
                        "log decr.", f"peak {sym} [{u}]", f"rms {sym} [{u}]", "note"],
                       rows))
    return 0


def _write_csv(path, res, data) -> None:
    """The CSV of one run: the record's columns (:meth:`SimulationResult.csv_header`) and
    a transducer's signal after the energies; a MIMO loop: its ``csv_columns`` (time,
    tip, each sensor channel, each actuator input)."""
    import numpy as np

    sig = data.get("sensor_signal")
    if data.get("mimo"):
        def blocks(chunk=4096):
            n = res.n_samples
            cols = np.column_stack([res.time_s, res.tip_displacement,
                                    np.asarray(res.sensor_signal).reshape(n, -1),
                                    np.asarray(res.force).reshape(n, -1)])
            for i in range(0, n, chunk):
                yield cols[i:i + chunk].tolist()

        write_csv(path, data["csv_columns"], blocks())
    elif sig is None:
        write_csv(path, res.csv_header(), res.iter_csv_rows())
    else:             # the transducer's signal, in its unit, after the energies
        def blocks(chunk=4096):
            s = res.sensor_signal
            for i, rows in enumerate(res.iter_csv_rows(chunk)):
                part = s[i * chunk:i * chunk + len(rows)]
                yield [r + [float(v)] for r, v in zip(rows, part)]

        write_csv(path, res.csv_header() + [sig["csv_column"]], blocks())
