"""``beamavc modes``: natural frequencies of the lumped model vs the continuum."""

from __future__ import annotations

from ._options import (
    add_model_options,
    add_output_options,
    check_outputs,
    csv_text,
    format_table,
    model_from_args,
    print_json,
)


def register(sub) -> None:
    p = sub.add_parser("modes", help="natural frequencies: lumped model vs exact continuum",
                       description="Natural frequencies of the lumped-parameter cantilever "
                                   "(section 2.2) beside the exact continuum (eq. 14), "
                                   "as in Table 2.")
    add_model_options(p)
    p.add_argument("--count", "-k", type=int, default=None, metavar="K",
                   help="number of lowest modes (default: all N when N <= 50, else 10)")
    add_output_options(p)
    p.set_defaults(run=run)


def compute(model, count: int | None) -> dict:
    """The data behind the table and the JSON output."""
    from .. import __version__
    from ..continuum import natural_frequencies_hz

    if count is None:
        count = model.n_dof if model.n_dof <= 50 else 10
    modes = model.modes(count)
    f = modes.frequencies_hz
    fc = natural_frequencies_hz(model.beam, modes.count)
    return {
        "n_elements": model.n_elements,
        "mass_model": model.mass_model,
        "stiffness_factor": model.eta,
        "mode": list(range(1, modes.count + 1)),
        "frequencies_hz": f.tolist(),
        "continuum_hz": fc.tolist(),
        "deviation_percent": (100.0 * (f - fc) / fc).tolist(),
        "damping_ratios": model.damping_ratios(modes).tolist(),
        "model": model.describe(),
        "beamavc_version": __version__,
    }


def run(args) -> int:
    check_outputs(args, "csv")
    model = model_from_args(args)
    data = compute(model, args.count)
    header = ["mode", "lumped_hz", "continuum_hz", "deviation_percent", "damping_ratio"]
    rows = list(zip(data["mode"], data["frequencies_hz"], data["continuum_hz"],
                    data["deviation_percent"], data["damping_ratios"]))
    if args.csv:
        from .._io import write_text

        write_text(args.csv, csv_text(header, rows))
    if args.json:
        print_json(data)
    else:
        print(f"Lumped cantilever, N = {model.n_elements}, {model.mass_model} mass, "
              f"eta = {model.eta:.6g}, damping: {model.damping.describe()}")
        print(format_table(["mode", "lumped [Hz]", "continuum [Hz]", "deviation [%]",
                            "zeta [-]"],
                           [[str(m), f"{a:.6g}", f"{b:.6g}", f"{c:+.3f}", f"{z:.3g}"]
                            for m, a, b, c, z in rows]))
    return 0
