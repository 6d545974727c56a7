"""``beamavc robust``: worst-case critical gain over uncertain beam parameters."""

from __future__ import annotations

from ._options import (
    add_model_options,
    add_output_options,
    check_outputs,
    format_table,
    model_from_args,
    print_json,
)
from ._table import add_option
from .margin import add_loop_options, loop_from_args


def register(sub) -> None:
    p = sub.add_parser("robust", help="worst-case critical gain over parameter ranges",
                       description="Robust critical gain: the smallest critical gain T_D "
                                   "over ranges (+- percent or LOW:HIGH) of the beam's "
                                   "parameters (youngs_modulus, density, thickness, width, "
                                   "length) and of its Rayleigh damping (alpha, beta), found "
                                   "by the corners of the box and differential evolution; "
                                   "with --gain the robust-stability verdict of that gain; "
                                   "with --certify a proof (see below).")
    add_model_options(p)
    add_loop_options(p)
    a = p.add_argument("--uncertainty", default=None,
                       metavar="NAME=PCT[,NAME=LOW:HIGH...]",
                       help="uncertain parameters: +- percent of the nominal value or an "
                            "absolute range LOW:HIGH (SI units), e.g. 'youngs_modulus=5,"
                            "density=2,alpha=50' or 'tip_mass=0:0.02'; the study file's "
                            "[uncertain] table (NAME = [low, high] or NAME = percent) is the "
                            "same thing; required (here or in --config FILE)")
    a.study_section = "uncertain"   # the [uncertain] table (_table.SECTION_OPTIONS)
    add_option(p, "controller.gain", flags=("--gain",), type="gain_list", default=None,
               metavar="T_D", help="gain [N s/m] whose robust stability is decided; MIMO loops "
                        "(several --actuator/--sensor channels): one gain for every channel "
                        "or a comma list G1,G2,... (then the critical gains are multipliers "
                        "of them)")
    p.add_argument("--maxiter", type=int, default=20, metavar="K",
                   help="differential-evolution generations (0: corners only); default 20")
    p.add_argument("--workers", type=int, default=None, metavar="P",
                   help="worker processes for the evaluations; default serial")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the evaluations on a Dask cluster (scheduler address)")
    add_option(p, "simulation.seed", metavar="S", help="random seed of the search; default 0")
    from ._bands import add_band_options
    from ._certify import add_certify_options
    from ._mu import add_mu_options

    add_certify_options(p)
    add_mu_options(p)
    add_band_options(p)
    add_output_options(p, csv=False)
    p.set_defaults(run=run)


def uncertainty_of(args) -> dict:
    """``{name: percent | [low, high]}`` of ``--uncertainty NAME=PCT,NAME=LOW:HIGH`` or of
    the study file's ``[uncertain]`` table (the option's value when it comes from
    ``--config``): one thing, checked by the same keys
    (:func:`beamavc.study.schema.parse_uncertain`)."""
    from ..study.schema import parse_uncertain

    if not args.uncertainty:
        raise ValueError("--uncertainty is required: give NAME=PCT[,NAME=LOW:HIGH...] or an "
                         "[uncertain] table in the study file of --config (e.g. "
                         "youngs_modulus = 5, tip_mass = [0.0, 0.02])")
    return parse_uncertain(args.uncertainty, "--uncertainty")


def _loop_at_gain(args):
    """(model, loop) of the options, the loop at --gain (SISO: T_D; MIMO G1,G2,...: the
    gain matrix, multiplier 1): the loop whose mu and bands are asked for."""
    from ._study import split_gain

    model = model_from_args(args)
    built, gain = split_gain(args.gain)
    loop = loop_from_args(args, model, built)
    return model, (loop if gain is None else loop.with_gain(gain))


def run(args) -> int:
    check_outputs(args, "bands")
    args.uncertainty = uncertainty_of(args)
    if args.bands is not None:
        from ..control.analysis.certify import parameter_ranges
        from ._bands import run_bands

        model, loop = _loop_at_gain(args)
        run_bands(args, loop, parameter_ranges(loop, args.uncertainty))
        if not (args.certify or args.mu or args.json):
            print(f"wrote {args.bands}")
            return 0
    if args.certify and args.mu:
        raise ValueError("--certify and --mu exclude each other; give one")
    if args.certify:
        from ._certify import run_certify

        return run_certify(args)
    if args.mu:
        from ..control.analysis.certify import parameter_ranges
        from ._mu import run_mu

        model, loop = _loop_at_gain(args)
        return run_mu(args, loop, model, parameter_ranges(loop, args.uncertainty))
    from .._validation import check_finite, check_int
    from ..control.analysis.robust import dask_map, parse_uncertainties, robust_critical_gain
    from ._study import split_gain

    model = model_from_args(args)
    built, gain = split_gain(args.gain)
    loop = loop_from_args(args, model, built)
    us = parse_uncertainties(args.uncertainty)
    check_int("--maxiter", args.maxiter, 0)
    if args.workers is not None and args.scheduler is not None:
        raise ValueError("--workers and --scheduler exclude each other")
    if args.scheduler:
        res = robust_critical_gain(loop, us, maxiter=args.maxiter, seed=args.seed,
                                   workers=dask_map(args.scheduler))
    elif args.workers is not None and check_int("--workers", args.workers, 1) > 1:
        # the sweep machinery's pool: spawned workers with one BLAS thread each, ended
        # at once (not awaited) on Ctrl-C or SIGTERM
        from .._pool import pool_map, pool_of

        with pool_of(args.workers) as pool:
            res = robust_critical_gain(loop, us, maxiter=args.maxiter, seed=args.seed,
                                       workers=lambda f, xs: pool_map(pool, f, xs))
    else:
        res = robust_critical_gain(loop, us, maxiter=args.maxiter, seed=args.seed)
    data = res.to_dict()
    if loop.is_mimo:              # the critical gains are multipliers of this K
        data.update(mimo=True, gain_matrix=loop.controller_system.D.tolist())
    if gain is not None:
        data["verdict"] = res.verdict(check_finite("--gain", gain)).to_dict()
    if args.json:
        data.update({"loop": loop.describe(), "model": model.describe()})
        print_json(data)
        return 0
    what, unit = ("multiplier", "") if loop.is_mimo else ("T_D", " N s/m")
    if loop.is_mimo:
        print(f"MIMO loop, gain matrix {data['gain_matrix']} x the multiplier")
    print(f"nominal critical {what} = {res.nominal_gain:.9g}{unit}; worst case over the "
          f"box: {res.worst_gain:.9g}{unit} ({res.evaluations} evaluations; corners alone "
          f"{res.corner_gain:.9g})")
    print(format_table(["parameter", "range", "worst value", "x nominal"],
                       [[u.name, f"+-{u.percent:g} %" if u.bounds is None else
                         f"{u.bounds[0]:g}:{u.bounds[1]:g}", f"{res.worst_parameters[u.name]:.6g}",
                         f"{res.worst_multipliers[u.name]:.4f}"] for u in res.uncertainties]))
    if "verdict" in data:
        print(data["verdict"]["verdict"])
    return 0
