"""The ``stepreach`` command line."""

from __future__ import annotations

import argparse
import errno
import os
import sys
import time

import numpy as np

from . import options


def _demo(args) -> int:
    """Numeric (C, CVODE) next to closed-form step maps for a few states."""
    import stepreach
    from stepreach import analytic

    ip = stepreach.IP(p_max=args.p_max, t_min=args.t_min)
    th0 = np.array([0.1, 0.2, 0.3, 0.5, 0.7, 0.8])
    x = np.array([0.4, 0.5, 0.6, 0.7, 0.5, 0.3])
    p = np.array([0.05, 0.1, 0.1, 0.15, 0.1, 0.05])
    r = ip.step(th0, x, p)
    cf1 = analytic.step_map(th0, x, p)
    cft = analytic.step_time(th0, analytic.step_angle(x))
    print(f"stepreach {stepreach.__version__}: IP step map, numeric (CVODE) vs closed form (eq. 5)")
    print(f"limits: {ip.limits}")
    print(
        f"{'theta0':>7} {'x_st':>5} {'p':>5} | {'theta1 (C)':>16} {'theta1 (eq. 5)':>16} "
        f"{'|d|':>8} | {'t_st (C)':>14} {'|d t_st|':>8} | failure"
    )
    for i in range(th0.size):
        d1 = abs(r.theta1[i] - cf1[i]) if r.viable[i] else float("nan")
        print(
            f"{th0[i]:7.3f} {x[i]:5.2f} {p[i]:5.2f} | {r.theta1[i]:16.12f} {cf1[i]:16.12f} "
            f"{d1:8.1e} | {r.t_st[i]:14.10f} {abs(r.t_st[i] - cft[i]):8.1e} | {r.failure[i]}"
        )
    return 0


def _parse_target(items):
    """'0.3' is a point target, '0.2:0.4' an interval; several items make a union."""
    out = []
    for it in items:
        for part in it.split(","):
            lo, sep, hi = part.partition(":")
            try:
                if sep and not (lo.strip() and hi.strip()):
                    raise ValueError
                a = float(lo)
                b = float(hi) if sep else a
            except ValueError:
                raise ValueError(
                    f"--target must be numbers like 0.3 or 0.2:0.4, got {part!r}"
                ) from None
            out.append((a, b))
    return out


def _fmt(iv) -> str:
    iv = np.asarray(iv).reshape(-1, 2)
    return " U ".join(f"[{a:.9f}, {b:.9f}]" for a, b in iv) if iv.size else "(empty)"


def print_table(reg, file=None) -> None:
    """C_n bounds for n = 1..nsteps and C_inf, with |C_2| / |C_inf|."""
    from .intervals import measure

    file = sys.stdout if file is None else file
    lim = dict(reg.limits)
    if reg.model == "lip":  # the LIP has no push-off
        lim.pop("p_max", None)
    if "tau_max" in (reg.model_spec or {}):  # the leg-mass model's torque limit
        lim["tau_max"] = reg.model_spec["tau_max"]
    lim = ", ".join(f"{k}={v:g}" for k, v in lim.items())
    print(
        f"target {_fmt(reg.target)}; limits {lim}; grid {reg.grid.size}, tol {reg.tol:g}", file=file
    )
    for n in range(1, reg.nsteps + 1):
        print(f"  C_{n:<3d} {_fmt(reg.C[n])}   |C_{n}| = {measure(reg.C[n]):.9f}", file=file)
    conv = reg.converged_at.as_dict()
    tag = f"(= C_{conv['C']})" if conv["C"] is not None else f"(not converged: C_{reg.nsteps})"
    print(f"  C_inf {_fmt(reg.C_inf)}   {tag}", file=file)
    if reg.nsteps >= 2:
        inf = measure(reg.C_inf)
        ratio = f"{measure(reg.C[2]) / inf:.4f}" if inf > 0 else "- (|C_inf| = 0)"
        print(f"  |C_2| / |C_inf| = {ratio}", file=file)
    ext = ", ".join(f"extended {u} {conv[u]}" for u in reg.control_names)  # one or two
    kern = _fmt(reg.kernel)
    if reg.kernel_iterations is None and reg.options.get("kernel", True):
        its = reg.options.get("kernel_max_steps")
        kern += (
            f" (not converged{f' in {its} iterations' if its else ''}: an outer bound; "
            f"--kernel-max-steps)"
        )
    print(
        f"  converged at: C {conv['C']}, {ext}; kernel {kern}",
        file=file,
    )
    print(
        f"  step-map evaluations {reg.stats.get('evals')}, endpoints decided "
        f"{reg.stats.get('endpoints')}, unconfirmed {reg.stats.get('unconfirmed')}",
        file=file,
    )


def _threads_default(v):
    """--threads, checked (an int in [1, 256]) before anything runs; default: the cores."""
    from .models import threads_arg

    return threads_arg(v) if v is not None else max(1, min(os.cpu_count() or 1, 256))


def _ratio(v) -> str:
    return "-" if v is None else f"{v:.4f}"


def _model_param_names() -> list:
    """Every model parameter and limit of the registry, each once, in the table's order."""
    from . import registry

    names = []
    for m in registry.MODELS:
        names += [k for k in registry.parameters(m) if k not in names]
    return names


def _flags_text(flags) -> str:
    """'--b applies', '--b, --tau-max apply': the verb agrees with the number of flags."""
    return f"{', '.join(flags)} {'applies' if len(flags) == 1 else 'apply'}"


def _model_flags(args):
    """Refuse flags the chosen model does not have, then fill in its defaults (from the
    registry)."""
    from . import registry

    takes = registry.parameters(args.model)
    given = [k for k in _model_param_names() if getattr(args, k) is not None]
    bad = [k for k in given if k not in takes]
    if bad:
        models = sorted({m for k in bad for m in registry.MODELS if k in registry.parameters(m)})
        flags = [registry.param(models[0], k).flag for k in bad]
        only = [m for m in registry.MODELS if all(k in registry.parameters(m) for k in bad)]
        where = f"--model {' or '.join(only)} only" if only else "other models only"
        raise ValueError(
            f"{_flags_text(flags)} to {where} (got --model {args.model}; it takes "
            f"{', '.join(registry.param(args.model, k).flag for k in takes)})"
        )
    for k in takes:
        if getattr(args, k) is None:
            setattr(args, k, registry.default(args.model, k))


def model_name_arg(v: str) -> str:
    """--model: a model of the C registry, or path/to/file.py:NAME (a user model)."""
    import stepreach

    names = stepreach.models.model_names()
    if v in names or _is_user_model(v):
        return v
    raise argparse.ArgumentTypeError(
        f"invalid choice: {v!r} (choose from {', '.join(map(repr, names))}, or "
        f"path/to/file.py:NAME for a user model)"
    )


def _is_user_model(v: str) -> bool:
    path, sep, name = v.rpartition(":")
    return bool(sep) and path.endswith(".py") and name.isidentifier()


def _user_model(args):
    """The user model of --model path/to/file.py:NAME with the limit flags given (a user
    model takes the limits, not the registry models' own parameters)."""
    from . import registry
    from .usermodel import load

    limits = tuple(registry.LIMITS)
    bad = [k for k in _model_param_names() if getattr(args, k) is not None and k not in limits]
    if bad:
        flags = ["--" + k.replace("_", "-") for k in bad]
        raise ValueError(
            f"{_flags_text(flags)} to the registry's models only (a user model takes "
            f"{', '.join(registry.LIMITS[k].flag for k in limits)})"
        )
    return load(args.model, **{k: getattr(args, k) for k in limits if getattr(args, k) is not None})


def _regions(args) -> int:
    import stepreach
    from ._io import check_writable
    from .fileformat import output_format

    user = _is_user_model(args.model)
    if not user:
        _model_flags(args)
    target = _parse_target(args.target)
    # every output checked before the computation, so that a finished run is not lost
    for flag, v in (("--json", args.json), ("--plot", args.plot)):
        if v is not None and not v.strip():
            raise ValueError(f"{flag} must be a file name, got {v!r}")
    if args.json:
        output_format(args.json, "--json")
        check_writable(args.json, "--json")
    if args.plot:
        if not args.plot.lower().endswith(".png"):
            raise ValueError(f"--plot must end in .png (a PNG is written), got {args.plot!r}")
        check_writable(args.plot, "--plot")
    from . import registry

    if user:
        model = _user_model(args)
        state = tuple(args.state) if args.state else model.state_interval
    else:
        model = registry.make_model(
            args.model, **{k: getattr(args, k) for k in registry.parameters(args.model)}
        )
        state = tuple(args.state) if args.state else registry.entry(args.model).default_state
    reg = stepreach.compute_regions(
        model,
        target,
        grid=args.grid,
        max_steps=args.max_steps,
        tol=args.tol,
        state=state,
        threads=_threads_default(args.threads),
        kernel_max_steps=args.kernel_max_steps,
    )
    wrote = []  # files first, then stdout (which may be closed or full)
    if args.json:
        reg.save(args.json)
        wrote.append(args.json)
    if args.plot:
        from . import plot

        plot.save(plot.regions_figure(reg), args.plot)
        wrote.append(args.plot)
    print_table(reg)
    for w in wrote:
        print(f"wrote {w}")
    if args.verify:
        from .certificates import INTEGRATORS

        # every model by CVODE's BDF; a user model by scipy's DOP853 in Python too
        ok = True
        for how in INTEGRATORS if user else INTEGRATORS[:1]:
            rep = stepreach.verify(
                reg, model=model, threads=_threads_default(args.threads), integrator=how
            )
            print(f"verify: {rep.format()}")
            ok = ok and rep.ok
        return 0 if ok else 1
    return 0


def _check_out(folder, files):
    """The output folder can be made (or is a folder) and each file in it can be written."""
    from ._io import check_folder, check_writable

    if not str(folder).strip():
        raise ValueError(f"--out must be a folder name, got {folder!r}")
    check_folder(folder, "--out")
    if os.path.isdir(folder):
        for f in files:
            check_writable(os.path.join(folder, f), "--out")


def _paper(args) -> int:
    """Fig. 2 (no limits) and Fig. 3 (p_max = 0.25, t_min = 0.5) for target 0.3.

    With two or more threads both figures are computed at once, each on half of them (the
    results do not depend on the thread count), and the two figures' files are written at
    once (Fig. 2's in a forked process where fork exists); the first computation to finish
    leaves a core to load matplotlib on. Nothing is written unless both computations
    succeed."""
    import stepreach
    from .compute import RegionRun, wait_runs

    names = ("fig2.json", "fig3.json", "fig2.png", "fig3.png")
    _check_out(args.out, names)
    threads = _threads_default(args.threads)
    # compute_regions' defaults for the rest (state, scan, kernel_max_steps, path)
    common = dict(grid=args.grid, max_steps=args.max_steps, tol=args.tol, kernel=True)
    models = (stepreach.IP(), stepreach.IP(p_max=0.25, t_min=0.5))
    t0 = time.monotonic()
    took = [0.0, 0.0]

    def finished(k, _):
        took[k] = time.monotonic() - t0
        from . import plot  # the first to finish leaves a core idle: import now, and load

        plot.warm_up()  # the fonts and the mathtext parser (a forked child inherits them)

    if threads >= 2:
        runs = [RegionRun(models[0], 0.3, threads=(threads + 1) // 2, **common)]
        try:
            runs.append(RegionRun(models[1], 0.3, threads=threads // 2, **common))
        except BaseException:
            runs[0].cancel()
            raise
        free, lim = wait_runs(runs, on_done=finished)
    else:
        free = wait_runs([RegionRun(models[0], 0.3, threads=1, **common)])[0]
        took[0] = time.monotonic() - t0
        lim = wait_runs([RegionRun(models[1], 0.3, threads=1, **common)])[0]
        took[1] = time.monotonic() - t0 - took[0]
    from . import plot

    os.makedirs(args.out, exist_ok=True)  # only now: a failed run leaves no empty folder
    path = lambda name: os.path.join(args.out, name)

    def fig2():  # Fig. 2's files (in the child: its share of the writing)
        plot.save(plot.regions_figure(free), path("fig2.png"))
        free.save(path("fig2.json"))

    child = _render_forked(fig2) if threads >= 2 else None
    lim.save(path("fig3.json"))
    plot.save(plot.limited_regions_figure(lim, free), path("fig3.png"))
    if child is None or not _join_forked(child):
        fig2()
    print(f"Fig. 2: no limits ({took[0]:.1f} s)")
    print_table(free)
    print(f"Fig. 3: p_max = 0.25, t_min = 0.5 ({took[1]:.1f} s)")
    print_table(lim)
    print(
        f"wrote fig2.png, fig3.png, fig2.json, fig3.json to {args.out}/ "
        f"(total {time.monotonic() - t0:.1f} s, {threads} threads)"
    )
    return 0


def _render_forked(job):
    """Run ``job`` (a plot written with an atomic rename) in a forked child; its pid, or None
    where fork does not exist. The child never returns into the caller's code."""
    if not hasattr(os, "fork"):
        return None
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            job()
            code = 0
        except BaseException:
            pass
        finally:
            os._exit(code)
    return pid


def _join_forked(pid, timeout=120.0) -> bool:
    """Wait for a child of :func:`_render_forked`; True if its job succeeded. A child still
    running after ``timeout`` seconds is killed (the caller then does the job itself), and so
    is one that Ctrl-C interrupts the wait for."""
    end = time.monotonic() + timeout
    try:
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                return os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
            if time.monotonic() > end:
                break
            time.sleep(0.01)
    except BaseException:
        _kill(pid)
        raise
    _kill(pid)
    return False


def _kill(pid) -> None:
    try:
        os.kill(pid, 9)
        os.waitpid(pid, 0)
    except OSError:
        pass


def _study(args) -> int:
    """The leg-mass study (and the LIP's): writes JSON and a figure, prints a table."""
    from . import plot, study

    _check_out(args.out, ("leg-mass-study.json", "leg-mass-study.png"))
    threads = _threads_default(args.threads)
    quick = dict(mass_ratios=(0.0, 0.25, 0.5)) if args.quick else {}
    lquick = dict(t_mins=(0.5, 1.0), x_maxs=(0.6, 1.0)) if args.quick else {}
    t0 = time.monotonic()
    rows = study.leg_mass(
        grid=args.grid,
        max_steps=args.max_steps,
        tol=args.tol,
        threads=threads,
        quiet=False,
        **quick,
    )
    lrows = study.lip(
        grid=args.grid,
        max_steps=max(args.max_steps, 25),
        tol=args.tol,
        threads=threads,
        quiet=False,
        **lquick,
    )
    os.makedirs(args.out, exist_ok=True)
    path_json = os.path.join(args.out, "leg-mass-study.json")
    doc = dict(
        leg_mass=study.rows_to_json(rows),
        lip=study.rows_to_json(lrows),
        grid=args.grid,
        tol=args.tol,
        max_steps=args.max_steps,
        lip_max_steps=max(args.max_steps, 25),
    )
    study.write_json(path_json, doc)
    plot.save(study.figure_leg_mass(rows, lrows), os.path.join(args.out, "leg-mass-study.png"))
    print(
        f"{'model':8s} {'law':6s} {'limits':22s} {'param':>10s} {'value':>6s} | "
        f"{'|C1|/|Cinf|':>11s} {'|C2|/|Cinf|':>11s} | converged C, u0, u1 | seconds"
    )
    for r in rows + lrows:
        conv = lambda v: "-" if v is None else str(v)
        print(
            f"{r.model:8s} {r.law:6s} {r.limits:22s} {r.parameter:>10s} {r.value:6.2f} | "
            f"{_ratio(r.ratio_1):>11s} {_ratio(r.ratio_2):>11s} | {conv(r.converged_C):>3s} "
            f"{conv(r.converged_u0):>3s} {conv(r.converged_u1):>3s}"
            + (
                f" (closed form {_ratio(r.closed_form_ratio_1)} {_ratio(r.closed_form_ratio_2)}, "
                f"n = {r.closed_form_converged})"
                if r.closed_form_ratio_1 is not None
                else ""
            )
            + f" | {r.seconds:.1f}"
        )
    print(
        f"wrote leg-mass-study.png and leg-mass-study.json to {args.out}/ "
        f"({time.monotonic() - t0:.1f} s, {threads} threads)"
    )
    return 0


def _silence_stdout():
    """stdout is closed or broken: point it at /dev/null so that the interpreter's final
    flush does not complain."""
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
        os.close(fd)
    except (OSError, ValueError, AttributeError):
        pass


def _as_flags(msg: str, parser: argparse.ArgumentParser) -> str:
    """A message that starts with a parameter's name ("max_steps must be ...") names the
    command's flag for it instead ("--max-steps must be ...")."""
    name = msg.split(" ", 1)[0]
    for a in parser._actions:
        if a.dest == name and a.option_strings:
            return a.option_strings[-1] + msg[len(name) :]
    return msg


def add_state_flag(parser) -> None:
    """--state LO HI, its help giving each model's default state interval (the registry's)."""
    from . import registry

    defaults = "; ".join(
        f"{m} {e.default_state[0]:g} {e.default_state[1]:g}" for m, e in registry.MODELS.items()
    )
    parser.add_argument(
        "--state",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        help=f"state interval (default {defaults})",
    )


def _add_model_flags(parser) -> None:
    """A flag per model parameter and limit of the registry (default None: not given), its
    help naming the models that take it, the unit, the range and the default."""
    from . import registry

    for k in _model_param_names():
        ms = [m for m in registry.MODELS if k in registry.parameters(m)]
        p = registry.param(ms[0], k)
        kw = dict(choices=list(p.choices)) if p.choices else dict(type=float)
        parser.add_argument(p.flag, dest=k, default=None, help=registry.flag_help(k), **kw)


def _parse_args(ap, argv):
    """``ap.parse_args(argv)``, with what it prints to stdout (--help, --version) written by
    us: argparse drops a failed write and exits 0, so that ``stepreach --version > /dev/full``
    seemed to succeed. A write that fails exits 1 with the error (141 for a closed pipe)."""
    import io

    real, sys.stdout = sys.stdout, io.StringIO()
    code = None
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        code = e.code
    finally:
        text, sys.stdout = sys.stdout.getvalue(), real
    if text:
        try:
            real.write(text)
            real.flush()
        except OSError as e:
            _silence_stdout()
            if e.errno == errno.EPIPE:
                raise SystemExit(141) from None
            print(f"stepreach: error: cannot write to stdout: {e.strerror or e}", file=sys.stderr)
            raise SystemExit(1) from None
    if code is not None:
        raise SystemExit(code)
    return args


class _Watched:
    """sys.stdout as it was, keeping the error of a write or flush to it that failed (so that
    the message can say it was stdout: a failed write's data is dropped, and a later flush
    succeeds)."""

    def __init__(self, f):
        self.wrapped, self.error = f, None

    def write(self, text):
        try:
            return self.wrapped.write(text)
        except OSError as e:
            self.error = e
            raise

    def flush(self):
        try:
            return self.wrapped.flush()
        except OSError as e:
            self.error = e
            raise

    def __getattr__(self, name):
        return getattr(self.wrapped, name)


def main(argv=None) -> int:
    if sys.stdout is None:  # started with stdout closed: what it would print goes nowhere
        sys.stdout = open(os.devnull, "w")
    out = sys.stdout = _Watched(sys.stdout)
    try:
        return _main(argv, out)
    finally:
        if sys.stdout is out:
            sys.stdout = out.wrapped


def _main(argv, out) -> int:
    import stepreach
    from . import registry

    ap = argparse.ArgumentParser(
        prog="stepreach",
        description="Step-to-step reachability of "
        "walking models (non-dimensional units, m = l = g = 1).",
    )
    ap.add_argument("--version", action="version", version=f"stepreach {stepreach.__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="numeric vs closed-form IP step maps for a few states")
    for k in ("p_max", "t_min"):
        p = registry.LIMITS[k]
        d.add_argument(
            p.flag, type=float, default=p.default, help=f"{p.help} (default {p.default_text()})"
        )
    d.set_defaults(func=_demo)

    r = sub.add_parser(
        "regions",
        help="n-step controllable regions of a model for a target",
        description="Units non-dimensional (m = l = g = 1); each model takes the "
        "flags marked with its name (defaults: stepreach.registry).",
    )
    r.add_argument(
        "--model",
        type=model_name_arg,
        default="ip",
        help="; ".join(f"{m}: {e.description}" for m, e in registry.MODELS.items())
        + "; or path/to/file.py:NAME, the user model NAME (a stepreach.usermodel."
        "Definition) of that file (default ip)",
    )
    _add_model_flags(r)
    add_state_flag(r)
    r.add_argument(
        "--target",
        action="append",
        required=True,
        help="a point 0.3 or an interval 0.2:0.4 (repeat for a union)",
    )
    for k in ("grid", "max_steps", "tol"):
        p = registry.REGION[k]
        r.add_argument(
            p.flag,
            type=int if p.kind == "int" else float,
            default=p.default,
            help=registry.flag_help(k),
        )
    r.add_argument("--threads", type=int, default=None, help="worker threads (default: cores)")
    r.add_argument("--json", help="write the result to a .json file (or a .npz archive)")
    r.add_argument("--plot", help="write a Fig. 2 style PNG (a .png file)")
    r.add_argument(
        "--verify",
        action="store_true",
        help="re-integrate the bracket of every extended region end with CVODE's BDF method "
        "at tolerances 100 times tighter (stepreach.verify), and for a user model also with "
        "scipy's DOP853 in Python; exit 1 if one does not hold",
    )
    r.add_argument(
        "--kernel-max-steps",
        type=int,
        default=options.default("kernel_max_steps"),
        help="iterations of the viability kernel at most (default "
        f"{options.default('kernel_max_steps')})",
    )
    r.set_defaults(func=_regions)

    pp = sub.add_parser("paper", help="the paper's Fig. 2 and Fig. 3 with a table of C_n")
    pp.add_argument("--out", default="stepreach-paper", help="output folder")
    pp.add_argument("--grid", type=int, default=1000, help="grid states N (default 1000)")
    pp.add_argument(
        "--max-steps",
        type=int,
        default=options.default("max_steps"),
        help=f"largest n (default {options.default('max_steps')})",
    )
    pp.add_argument(
        "--tol",
        type=float,
        default=options.default("tol"),
        help=f"boundary tolerance (default {options.default('tol'):g})",
    )
    pp.add_argument("--threads", type=int, default=None, help="worker threads (default: cores)")
    pp.set_defaults(func=_paper)

    st = sub.add_parser("study", help="studies beyond the paper: 'leg-mass' (with the LIP's)")
    st.add_argument("name", choices=["leg-mass"], help="which study")
    st.add_argument("--out", default="stepreach-study", help="output folder")
    st.add_argument("--grid", type=int, default=40, help="grid states N (default 40)")
    st.add_argument(
        "--max-steps",
        type=int,
        default=20,
        help="largest n (default 20; at least 25 for the LIP rows, whose C_n "
        "converge geometrically)",
    )
    st.add_argument(
        "--tol", type=float, default=1e-6, help="boundary and convergence tolerance (default 1e-6)"
    )
    st.add_argument(
        "--threads",
        type=int,
        default=None,
        help="region computations at once, one thread each (default: cores)",
    )
    st.add_argument("--quick", action="store_true", help="fewer parameter values (a smoke run)")
    st.set_defaults(func=_study)
    from .cli_sweep import add_cli

    add_cli(sub)
    args = _parse_args(ap, argv)
    from .errors import StepreachError

    try:
        rc = args.func(args)
    except (StepreachError, ValueError) as e:
        print(f"stepreach: error: {_as_flags(str(e), sub.choices[args.command])}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("stepreach: interrupted", file=sys.stderr)
        return 130
    except OSError as e:
        return _os_error(e, out)
    try:
        sys.stdout.flush()
    except OSError as e:  # what was printed could not be written (a full disk, a closed pipe)
        return _os_error(e, out)
    return rc


def _os_error(e: OSError, out: _Watched) -> int:
    """The exit code and message of an OSError out of a command: 141 quietly for a closed
    pipe (| head: the files are written), else 1 with the error, naming stdout if it was a
    write to stdout that failed."""
    if e.errno == errno.EPIPE:
        _silence_stdout()
        return 141
    what = str(e)
    if e is out.error:
        what = f"cannot write to stdout: {e.strerror or e}"
    try:
        sys.stdout.flush()
    except OSError:  # stdout is gone too
        pass
    if out.error is not None:
        _silence_stdout()
    print(f"stepreach: error: {what}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
