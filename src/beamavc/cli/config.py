"""``beamavc config``: the effective study as TOML, or a commented template.

``beamavc config --show --config study.toml -N 10`` prints the study that a
command given the same ``--config`` and options would use (file values,
overridden by the options); ``beamavc config --template`` prints a commented
starting file with every key at its default.
"""

from __future__ import annotations

from ._options import add_model_options, output_option


def register(sub) -> None:
    p = sub.add_parser("config", help="show the effective study (TOML) or a template",
                       description="Print the effective study as TOML (--show: the study "
                                   "file given with --config, overridden by the options) or "
                                   "a commented template with every key (--template).")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--show", action="store_true",
                      help="print the effective study (default)")
    what.add_argument("--template", action="store_true",
                      help="print a commented study file with every key at its default")
    add_model_options(p, fe=True)
    s = p.add_argument_group("loop, controller, sampling, simulation, frequency")
    s.add_argument("--actuator", type=int, default=1, metavar="NODE",
                   help="actuator node (1 = next to the clamp); default 1")
    s.add_argument("--sensor", type=int, default=None, metavar="NODE",
                   help="sensor node; default N (the free end)")
    s.add_argument("--quantity", default="velocity",
                   metavar="{displacement,velocity,acceleration}",
                   help="measured quantity; default velocity")
    s.add_argument("--gain", type=float, default=7.0, metavar="TD",
                   help="velocity-feedback gain T_D [N s/m]; default 7")
    s.add_argument("--kp", type=float, default=0.0, metavar="KP",
                   help="proportional gain k_P [N/m]; default 0")
    s.add_argument("--sample-time", type=float, default=None, metavar="S",
                   help="sampling period [s]; default: continuous")
    s.add_argument("--delay-samples", type=int, default=0, metavar="K",
                   help="loop delay in samples; default 0")
    s.add_argument("--duration", type=float, default=1.0, metavar="S",
                   help="simulated time [s]; default 1")
    s.add_argument("--sample-rate", type=float, default=10000.0, metavar="HZ",
                   help="output sample rate [Hz]; default 10000")
    s.add_argument("--tip-force", type=float, default=10.0, metavar="N",
                   help="initial static tip force [N] (eq. 26); default 10")
    s.add_argument("--seed", type=int, default=0, metavar="SEED",
                   help="seed of random inputs; default 0")
    s.add_argument("--fmin", type=float, default=1.0, metavar="HZ",
                   help="lowest frequency [Hz]; default 1")
    s.add_argument("--fmax", type=float, default=1000.0, metavar="HZ",
                   help="highest frequency [Hz]; default 1000")
    s.add_argument("--points", type=int, default=2000, metavar="K",
                   help="number of frequencies; default 2000")
    g = p.add_argument_group("output")
    output_option(g, "--output", "-o", help="write the TOML to FILE instead of stdout")
    g.add_argument("--force", action="store_true", help="overwrite an existing --output")
    p.set_defaults(run=run)


def study_from_args(args):
    """The validated :class:`~beamavc.config.Study` that ``args`` describe."""
    from ..config import study_from_dict
    from ._options import effective_study

    data = effective_study(args)
    return study_from_dict(data)


def run(args) -> int:
    from ..config import template

    if args.template:
        text = template()
    else:
        text = study_from_args(args).to_toml()
    if args.output:
        from .._io import write_text

        write_text(args.output, text)
    else:
        print(text, end="")
    return 0
