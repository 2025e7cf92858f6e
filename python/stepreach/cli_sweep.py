"""The ``stepreach sweep`` subcommand: its flags, their parsing (a value, a range or a list
makes a fixed value or an axis) and what it prints and writes. Units non-dimensional
(m = l = g = 1)."""

from __future__ import annotations

import sys
import time

import numpy as np

from . import registry
from .errors import InvalidArgument
from .sweeps import MAX_POINTS, STATUS_FAILED, Terminated, open_sweep, summary, sweep
from .sweeps.runners import MAX_SCHEDULER_TIMEOUT


def _cli_params() -> list:
    """(name, Param, the models that take it) of every flag of a parameter, in the registry's
    order: the models' parameters and limits, then the region settings."""
    out, seen = [], set()
    for m in registry.MODELS:
        for k in registry.parameters(m):
            if k not in seen:
                seen.add(k)
                ms = [n for n in registry.MODELS if k in registry.parameters(n)]
                out.append((k, registry.param(m, k), ms))
    return out + [(k, p, list(registry.MODELS)) for k, p in registry.REGION.items()]


def parse_axis(text, flag):
    """'0.3' is a fixed value, '0.05:0.5:10' ten values from 0.05 to 0.5 (both included; a
    range has at least two), '0.1,0.2,0.4' a list; 'mirror,lead' for the law. ``flag`` names
    the flag in the messages."""
    text = text.strip()
    if flag == "--law":
        vals = [v.strip() for v in text.split(",")]
        return vals if "," in text else vals[0]
    if flag == "--target" and text.count(":") == 1:
        raise InvalidArgument(
            f"--target takes point targets (a value, a list or a range "
            f"START:STOP:COUNT of them), got {text!r}: an interval target is "
            f"`stepreach regions --target LO:HI`"
        )
    try:
        if ":" in text:
            a, b, n = text.split(":")
            n = int(n)
            if not 2 <= n <= MAX_POINTS:
                raise ValueError
            return [float(v) for v in np.linspace(float(a), float(b), n)]
        if "," in text:
            return [float(v) for v in text.split(",")]
        return float(text)
    except ValueError:
        raise InvalidArgument(
            f"{flag} must be a value (0.3), a range START:STOP:COUNT "
            f"(0.05:0.5:10: COUNT values from START to STOP, both included; "
            f"COUNT an int in [2, {MAX_POINTS}], one value is given alone) "
            f"or a list (0.1,0.2,0.4), got {text!r}"
        ) from None


def named_params(items) -> dict:
    """--param NAME=VALUE items as {NAME: a value or an axis} (parse_axis), each name once."""
    out = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name.isidentifier() or not text.strip():
            raise InvalidArgument(
                f"--param takes NAME=VALUE (a parameter's name, then a value, a range "
                f"START:STOP:COUNT or a list), got {item!r}"
            )
        if name in out:
            raise InvalidArgument(f"--param {name} was given twice: give it once")
        out[name] = parse_axis(text, f"--param {name}")
    return out


def add_cli(sub) -> None:
    """Register the ``sweep`` subcommand on an argparse subparsers object."""
    s = sub.add_parser(
        "sweep",
        help="regions over a product of parameter axes (on Dask), stored in Zarr; resumable",
        description="Each of the parameter flags takes a value (0.3), a range "
        "START:STOP:COUNT (0.05:0.5:10: COUNT >= 2 values from START to STOP, both "
        "included) or a list (0.1,0.2): ranges and lists are axes of the sweep; "
        "--target's values are point targets (mid-stance rates), one per point. "
        "p_max and tau_max take inf (no limit). Units non-dimensional "
        "(m = l = g = 1); defaults from stepreach.registry.",
    )
    from .cli import add_state_flag, model_name_arg

    s.add_argument(
        "--model",
        type=model_name_arg,
        default="ip",
        help="; ".join(f"{m}: {e.description}" for m, e in registry.MODELS.items())
        + "; or path/to/file.py:NAME, the user model NAME (a stepreach.usermodel."
        "Definition) of that file, whose own parameters --param sets (default ip)",
    )
    for key, p, _ in _cli_params():
        s.add_argument(
            p.flag, dest=key, default=None, action="append", help=registry.flag_help(key)
        )
    s.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a parameter of the model by its name, with a value, a range or a list as the "
        "flags take them (a user model's own parameters; repeat for several)",
    )
    add_state_flag(s)
    s.add_argument(
        "--scan",
        default="32",
        help="samples per control of the box scan that "
        "brackets the feasible controls: N or N0,N1 (default 32)",
    )
    s.add_argument(
        "--store", help="Zarr folder the points are written to (continued if it holds this sweep)"
    )
    s.add_argument(
        "--scheduler",
        help="address of a running dask scheduler (tcp://host:port); default: a local cluster",
    )
    s.add_argument(
        "--scheduler-timeout",
        type=float,
        default=30.0,
        metavar="SECONDS",
        help=f"how long to wait for --scheduler to answer, in (0, "
        f"{MAX_SCHEDULER_TIMEOUT:g}] seconds (default 30)",
    )
    s.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local cluster worker processes "
        "(default: one per core; not with --scheduler or --serial)",
    )
    s.add_argument("--serial", action="store_true", help="compute in this process, no cluster")
    s.add_argument("--threads", type=int, default=1, help="threads per region computation (1)")
    s.add_argument(
        "--save-regions",
        action="store_true",
        help="save each point's whole result in the store (regions/)",
    )
    s.add_argument(
        "--plot",
        help="write the map (PNG) of |C_2| / |C_inf| over the first two "
        "numeric axes (p_max = inf a column of its own), a row of panels per value "
        "of any further axis",
    )
    s.add_argument(
        "--legmass-store",
        help="with --plot: a leg-mass sweep store (over "
        "--mass-ratio and --law) for the figure's third panel",
    )
    s.add_argument("--summary", help="write a JSON summary of the sweep (small) to this file")
    s.set_defaults(func=run)


def run(args) -> int:
    from ._io import check_writable

    params = {}
    for key, p, _ in _cli_params():
        flag = p.flag
        v = getattr(args, key)
        if v is None:
            continue
        if len(v) > 1:  # the last one would win silently
            raise InvalidArgument(
                f"{flag} was given {len(v)} times: give it once (a list "
                f"0.1,0.2 or a range START:STOP:COUNT makes an axis; a sweep's "
                f"target is one mid-stance rate per point)"
            )
        params[key] = parse_axis(v[0], flag)
        if key in ("grid", "max_steps"):  # integers, written as integers (as `regions` wants)
            for t in v[0].replace(":", ",").split(",")[: (2 if ":" in v[0] else None)]:
                if not t.strip().lstrip("+").isdigit():
                    raise InvalidArgument(f"{flag} takes integers, got {v[0]!r}")
    for key, v in named_params(args.param).items():
        if key in params:
            raise InvalidArgument(
                f"--param {key} sets what a flag of the same name sets already: give it once"
            )
        params[key] = v
    if "target" not in params:
        raise InvalidArgument("--target is required (a mid-stance rate, a range or a list)")
    if isinstance(params["target"], list):  # an axis of point targets
        params = {("targets" if k == "target" else k): v for k, v in params.items()}
    for flag, v in (("--summary", args.summary), ("--plot", args.plot), ("--store", args.store)):
        if v is not None and not v.strip():
            raise InvalidArgument(f"{flag} must be a file or folder name, got {v!r}")
    if args.plot:
        if not args.plot.lower().endswith(".png"):
            raise InvalidArgument(f"--plot must end in .png (a PNG is written), got {args.plot!r}")
        check_writable(args.plot, "--plot")
    if args.summary:
        if not args.summary.lower().endswith(".json"):
            raise InvalidArgument(f"--summary must end in .json, got {args.summary!r}")
        check_writable(args.summary, "--summary")
    if args.legmass_store and not args.plot:
        raise InvalidArgument("--legmass-store is for the figure: give --plot too")
    lm = open_sweep(args.legmass_store) if args.legmass_store else None
    if args.serial and (args.scheduler or args.workers):
        raise InvalidArgument("--serial computes in this process: no --scheduler or --workers")
    if args.scheduler and args.workers:
        raise InvalidArgument(
            "--workers sets the processes of the local cluster: not with "
            "--scheduler (its cluster has the workers it has)"
        )
    try:
        scan = tuple(int(v) for v in args.scan.split(","))
        scan = scan * 2 if len(scan) == 1 else scan
    except ValueError:
        raise InvalidArgument(
            f"--scan must be an int or two ints N0,N1, got {args.scan!r}"
        ) from None
    if args.plot:  # what the figure needs, before the sweep runs
        numeric = [
            k for k, v in params.items() if k != "law" and isinstance(v, list) and len(v) > 1
        ]
        if len(numeric) < 2:
            raise InvalidArgument(
                f"--plot maps two numeric axes of more than one value; this "
                f"sweep has {numeric or 'none'} (a law axis is not mapped)"
            )
        from .plot import sweep_layout

        try:
            sweep_layout(
                [
                    ("target" if k == "targets" else k, v if isinstance(v, list) else [v])
                    for k, v in params.items()
                ]
            )
        except InvalidArgument as e:
            raise InvalidArgument(f"--plot: {e}") from None
        if lm is not None and "mass_ratio" not in lm["status"].dims:
            raise InvalidArgument(
                f"--legmass-store {args.legmass_store!r} is not a sweep over "
                f"--mass-ratio (the leg-mass panel plots against it)"
            )
    t0 = time.monotonic()
    try:
        ds = sweep(
            args.model,
            store=args.store,
            scan=scan,
            scheduler=args.scheduler,
            workers=args.workers,
            executor="serial" if args.serial else None,
            save_regions=args.save_regions,
            scheduler_timeout=args.scheduler_timeout,
            state=tuple(args.state) if args.state else None,
            threads=args.threads,
            **params,
        )
    except Terminated:
        print(
            "stepreach: terminated (SIGTERM); the points not finished were cancelled (a local "
            "cluster shut down), the store keeps every point finished",
            file=sys.stderr,
        )
        return 143
    secs = time.monotonic() - t0
    s = summary(ds)
    wrote = []
    if args.summary:
        from .study import write_json

        write_json(args.summary, s)
        wrote.append(args.summary)
    if args.plot:
        from . import plot

        plot.save(plot.sweep_figure(ds, legmass=lm), args.plot)
        wrote.append(args.plot)
    dims = s["dims"]
    print(
        f"sweep of {s['points']} points over {', '.join(f'{d} ({ds.sizes[d]})' for d in dims) or 'no axes'}: "
        f"{ds.attrs['points_computed']} computed, {ds.attrs['points_skipped']} already in the "
        f"store, {s['failed']} failed ({secs:.1f} s)"
    )
    sh = lambda v: "-" if v is None else f"{100 * v:.0f} %"
    print(
        f"|C_2| / |C_inf| >= 0.99 at {sh(s['share_ratio_2_at_least_0.99'])} of the points, "
        f">= 0.95 at {sh(s['share_ratio_2_at_least_0.95'])} (points with |C_inf| > 0)"
    )
    if len(dims) == 2 and ds.sizes[dims[0]] * ds.sizes[dims[1]] <= 400:
        a, b = dims
        print(f"|C_2| / |C_inf| ({a} down, {b} across):")
        print(
            f"{a:>8s} | "
            + " ".join(
                f"{v:>6.3g}" if not isinstance(v, str) else f"{v:>6s}"
                for v in ds[b].values.tolist()
            )
        )
        for i, va in enumerate(ds[a].values.tolist()):
            row = ds["ratio_2"].values[i]
            st = ds["status"].values[i]
            cells = [
                "  fail"
                if st[j] == STATUS_FAILED
                else "     -"
                if not np.isfinite(row[j])
                else f"{row[j]:6.3f}"
                for j in range(row.size)
            ]
            print(
                (f"{va:>8.3g}" if not isinstance(va, str) else f"{va:>8s}")
                + " | "
                + " ".join(cells)
            )
    for w in wrote:
        print(f"wrote {w}")
    return 0
