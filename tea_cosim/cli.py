"""The ``tea-cosim`` command.

Examples
--------
.. code-block:: console

    $ tea-cosim fmu build                 # fmus/TeaPlucking/*.mo -> fmus/LeafOnBranch.fmu
    $ tea-cosim fmu check                 # exit 1 when the FMU is missing, invalid or stale
    $ tea-cosim measure-k --k 300         # the robot's stiffness measurement on a branch of k = 300 N/m
    $ tea-cosim generate --k 320 --strategy probabilistic --out motion.csv
    $ tea-cosim learn my_logs/ --k 150 --k 600 --out-dir motions/
    $ tea-cosim experiment --trials 20 --workers 2
    $ tea-cosim study --fast 1            # every notebook, executed into results/
    $ tea-cosim teach --out demos/ --seed 3   # the simulated teachers' CSV demonstrations, with a manifest
    $ tea-cosim check-world --seed 2      # the calibration targets; exit 1 when one fails
    $ tea-cosim calibrate --out world.json    # fit the world's free parameters to the targets

Exit codes: 0 success; 1 a tea_cosim error (bad input, missing or stale FMU, a failed run), with a one-line
message on stderr; 2 a usage error (unknown option or missing argument); 130 interrupted (Ctrl-C), 143
terminated (SIGTERM), after removing what the run had started to write.
"""

import argparse
import sys
from pathlib import Path

from .errors import InputError, TeaCosimError

__all__ = ["main", "build_parser"]

EXIT_OK, EXIT_ERROR, EXIT_USAGE = 0, 1, 2
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143  # the shell's 128 + SIGINT, 128 + SIGTERM


def _fmu_build(args):
    from .modelica import build_fmu

    from .modelica.build import LARGE_ANGLE_MODEL_NAME, MODEL_NAME, large_angle_fmu_path

    if args.model == "all":
        # both plants share the package sources, so a change to any .mo file makes both stale
        for name, out in ((MODEL_NAME, args.out), (LARGE_ANGLE_MODEL_NAME, large_angle_fmu_path())):
            print(f"built {build_fmu(source_dir=args.source, out=out, model_name=name)}")
        return
    path = build_fmu(source_dir=args.source, out=args.out, model_name=args.model)
    print(f"built {path}")


def _fmu_check(args):
    from .modelica import check_fmu

    stamp = check_fmu(fmu=args.fmu, source_dir=args.source)
    binary = stamp["members_sha256"].get("binaries/linux64/LeafOnBranch.so", "?")
    print(f"ok: {args.fmu or 'fmus/LeafOnBranch.fmu'} is intact and matches its Modelica sources and build "
          f"(sources sha256 {stamp['modelica_sha256'][:12]}, binary sha256 {binary[:12]})")


def _measure_k(args):
    from .cosim import CoSimulation
    from .population import LeafPopulation
    from .stiffness import StiffnessProcedure, measure_stiffness

    if args.k is not None:
        leaf, source = {"branchStiffness": args.k}, f"a branch of k = {args.k:g} N/m"
    else:
        drawn = LeafPopulation().draw(1, random_state=args.seed)[0]
        leaf, source = drawn.parameters, f"a leaf drawn from the population (seed {args.seed})"
    procedure = StiffnessProcedure(averaging_time=args.averaging, lift=args.lift)
    m = measure_stiffness(CoSimulation(), leaf=leaf, procedure=procedure, random_state=args.seed)
    print(f"{source}: measured k = {m.stiffness:.1f} ± {m.standard_error:.1f} N/m "
          f"(true {m.true_stiffness:.1f} N/m, lift {1e3 * m.lift:.2f} mm)")


def _model(args):
    from .pipeline import default_demonstrations, learn, load_demonstrations

    if getattr(args, "demos", None):
        demos = load_demonstrations(args.demos)
        origin = f"{len(demos.learning)} demonstrations from {args.demos}"
    else:
        demos = default_demonstrations(seed=args.seed)
        origin = f"the simulated teachers' default set (seed {args.seed})"
    return demos, learn(demos, random_state=args.seed, n_bootstrap=0), origin


_EXTRAPOLATED_NOTE = " (k outside the taught range: extrapolated)"


def _write_motion(motion, path):
    from .demos import write_csv

    # the flag travels with the file: a motion made outside the taught stiffnesses is a guess
    write_csv(motion.as_demonstration({"simulated_model": "yes",
                                       "extrapolated": "yes" if motion.extrapolated else "no"}), path)


def _inside_demonstrations(path, demos_dir):
    """True when ``path`` would be read back as a demonstration of ``demos_dir`` (a ``*.csv`` directly in it)."""
    return (demos_dir is not None and Path(path).suffix.lower() == ".csv"
            and Path(path).resolve().parent == Path(demos_dir).resolve())


def _generate(args):
    from .motion import generate

    if _inside_demonstrations(args.out, args.demos):
        raise TeaCosimError(f"Parameter `--out`: {args.out} is in the demonstration folder {args.demos}; a motion "
                            "written there would overwrite or join the demonstrations it was learned from")
    _, model, origin = _model(args)
    motion = generate(model, args.k, args.strategy)
    _write_motion(motion, args.out)
    note = _EXTRAPOLATED_NOTE if motion.extrapolated else ""
    print(f"{args.strategy} motion for k = {args.k:g} N/m from {origin}: T = {motion.motion_time} steps "
          f"({motion.time[-1]:.1f} s at 10 Hz), final (y, z, thetaX) = "
          f"({motion.final_displacement[0]:.4f} m, {motion.final_displacement[1]:.4f} m, "
          f"{motion.final_displacement[2]:.3f} rad){note} -> {args.out}")


def _learn(args):
    from .motion import generate

    args.demos = args.directory
    out_dir = Path(args.out_dir) if args.out_dir else None
    if out_dir is not None and out_dir.resolve() == Path(args.directory).resolve():
        raise TeaCosimError(f"Parameter `--out-dir`: {args.out_dir} is the demonstration folder; the motions "
                            "written there would be learned from by the next `learn`: give another folder")
    names = {}
    for k in args.k or []:
        name = f"motion_{args.strategy}_k{k:g}.csv"
        if name in names:
            raise TeaCosimError(f"Parameter `--k`: {names[name]!r} and {k!r} give the same file name {name}; "
                                "give each stiffness once, differing in its first 6 significant digits")
        names[name] = k
    demos, model, origin = _model(args)
    print(f"learned from {origin}: {len(demos.low)} low (mean k1 = {model.k1:.0f} N/m), "
          f"{len(demos.high)} high (mean k2 = {model.k2:.0f} N/m)")
    print(f"motion time law: {model.timing.formula}  (T1 = {model.T1:.1f}, T2 = {model.T2:.1f} steps)")
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    for name, k in names.items():
        motion = generate(model, k, args.strategy)
        line = f"k = {k:g} N/m: T = {motion.motion_time} steps"
        if motion.extrapolated:
            line += _EXTRAPOLATED_NOTE
        if out_dir is not None:
            path = out_dir / name
            _write_motion(motion, path)
            line += f" -> {path}"
        print(line)


def _experiment(args):
    from ._signals import child_tempdir
    from .experiment import (check_results_path, check_scheduler_address, make_client, outcome_table, run_trials,
                             write_results)

    if args.out:  # before any trial runs: a bad place must not cost the whole run
        check_results_path(args.out)
    if args.scheduler:
        check_scheduler_address(args.scheduler)
    _, model, origin = _model(args)
    # the local workers extract their FMUs into this folder, removed even when a worker is killed
    with child_tempdir():
        client = None
        if args.scheduler or args.workers > 0:
            client = make_client(address=args.scheduler, n_workers=max(args.workers, 1))
        try:
            table = run_trials(model, args.trials, seed=args.seed, client=client, progress=args.progress)
        finally:
            if client is not None:
                client.close()
    if args.out:
        meta = dict(table.attrs.get("config", {}), demonstrations=origin)
        csv, sidecar = write_results(table, args.out, metadata=meta)
        print(f"trials -> {csv} (run recorded in {sidecar})")
    print(f"{args.trials} leaves, every strategy on each (simulated), from {origin}:")
    print(outcome_table(table).to_string())


def _study(args):
    from .study import run_study

    import ast

    overrides = {}
    for item in args.set or []:
        name, sep, text = item.partition("=")
        if not sep or not name.isidentifier():
            raise TeaCosimError(f"Parameter `--set`: expected NAME=VALUE, got {item!r}")
        try:
            overrides[name] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            overrides[name] = text  # a plain word is a string
    run_study(out_dir=args.out, fast=bool(args.fast), benchmarks=not args.no_benchmarks, parameters=overrides)


def _teach(args):
    import json

    from ._atomic import write_atomic
    from .demos import write_csv
    from .world import get_world, teach

    world = get_world(args.world)
    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise TeaCosimError(f"Parameter `--out`: {out} exists and is not an empty folder; choose a new one")
    demos = teach(world, seed=args.seed)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for group, items in (("low", demos.low), ("high", demos.high), ("mid", demos.heldout)):
        for i, d in enumerate(items):
            name = f"{group}_{i + 1:02d}_k{d.stiffness:.0f}.csv"
            write_csv(d, out / name)
            files.append({"file": name, "group": group, "stiffness_N_per_m": round(d.stiffness, 3),
                          "motion_time_steps": d.motion_time, "teacher": d.metadata.get("teacher", "")})
    manifest = {"world": world.name, "seed": args.seed, "simulated": True,
                "k_bands_N_per_m": {g: list(b) for g, b in world.k_bands.items()},
                "discarded": demos.discarded, "files": files,
                "note": "low and high are the groups to learn from; mid are intermediate, held out (Table II)"}
    write_atomic(out / "manifest.json", json.dumps(manifest, indent=2) + "\n")
    print(f"taught {len(demos.low)} low, {len(demos.high)} high and {len(demos.heldout)} mid demonstrations "
          f"in world {world.name!r} (seed {args.seed}) into {out}/")


def _check_world(args):
    from .calibration import check_world, exponent_identifiability, gather_evidence

    evidence = gather_evidence(args.world, seed=args.seed, n_measure=args.measure, n_mechanisms=args.mechanisms)
    table = check_world(evidence=evidence)
    width = max(len(i) for i in table["id"])
    for row in table.itertuples():
        mark = {True: "ok  ", False: "FAIL", None: "n/a "}[row.holds if row.holds is None else bool(row.holds)]
        if row.gives_way and not row.holds:
            mark = "GIVES WAY"
        print(f"{mark:<9} {row.id:<{width}}  {row.detail}")
    # one teaching's exponent is a noisy estimate: say how noisy, so that a pass or a failure can be read
    taught = evidence.group("all")
    ident = exponent_identifiability([d.stiffness for d in taught], [d.motion_time for d in taught],
                                     random_state=args.seed)
    q10, q50, q90 = ident["b_quantiles"]
    print(f"note: at this teaching's scatter ({100 * ident['relative_scatter']:.0f} % about its best fit), teachings "
          f"that follow eq. (10) exactly give b in T3-exponent's band in {100 * ident['share_in_band']:.0f} % of "
          f"cases (b from {q10:.2f} to {q90:.2f}, 10-90 %)")
    failed = [r.id for r in table.itertuples() if r.holds is not None and not bool(r.holds) and not r.gives_way]
    given = [r.id for r in table.itertuples() if r.gives_way and not r.holds]
    if failed:
        raise TeaCosimError(f"{len(failed)} target(s) failed: {', '.join(failed)}")
    where = f"in world {args.world or 'calibrated'!r} (seed {args.seed})"
    if given:
        print(f"every other target holds {where}; {', '.join(given)} give(s) way "
              "(tea_cosim.calibration.GIVES_WAY says why)")
    else:
        print(f"every target holds {where}")


def _calibrate(args):
    from .calibration import FREE_PARAMETERS, calibrate
    from .world import WORLD_DIR

    out = Path(args.out) if args.out else WORLD_DIR / "calibrated.json"
    by_name = {p.name: p for p in FREE_PARAMETERS}
    unknown = [n for n in (args.free or []) if n not in by_name]
    if unknown:
        raise InputError(f"Parameter `--free`: unknown {unknown}; expected names among {sorted(by_name)}")
    free = tuple(by_name[n] for n in args.free) if args.free else FREE_PARAMETERS
    res = calibrate(args.base, free=free, seeds=tuple(args.seeds), max_evaluations=args.evaluations,
                    random_state=args.random_state, workers=args.workers,
                    progress=lambda i, v, x: print(f"  evaluation {i}: objective {v:.4g}", flush=True))
    res.world.write(out)
    print(f"objective {res.objective:.4g} after {len(res.history)} evaluations; wrote {out}")
    for name, value in res.values.items():
        print(f"  {name} = {value:.6g}")


def _positive_float(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return v


def _positive_int(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _seed(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"a seed must be a whole number >= 0, got {v}")
    return v


def build_parser():
    """The argument parser of ``tea-cosim``."""
    from .motion import STRATEGIES

    parser = argparse.ArgumentParser(
        prog="tea-cosim",
        description="Co-simulation study of ProMP plucking motions for a tea-harvesting Jaco2 arm.",
        epilog="Exit codes: 0 success, 1 a tea_cosim error (message on stderr), 2 a usage error.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    fmu = sub.add_parser("fmu", help="build or check the plant FMU")
    fmu_sub = fmu.add_subparsers(dest="fmu_command", required=True)
    b = fmu_sub.add_parser("build", help="build fmus/LeafOnBranch.fmu from the Modelica sources",
                           epilog="example: tea-cosim fmu build --out /tmp/LeafOnBranch.fmu")
    b.add_argument("--source", default=None, help="Modelica package folder (default fmus/TeaPlucking)")
    b.add_argument("--out", default=None, help="output FMU path (default fmus/LeafOnBranch.fmu)")
    b.add_argument("--model", default="TeaPlucking.LeafOnBranch",
                   help="the model to build, or 'all' for the study's plant and fmus/LeafOnBranchLargeAngle.fmu")
    b.set_defaults(func=_fmu_build)
    c = fmu_sub.add_parser("check", help="fail when the FMU is missing, invalid or stale",
                           epilog="example: tea-cosim fmu check || tea-cosim fmu build")
    c.add_argument("--fmu", default=None, help="FMU to check (default fmus/LeafOnBranch.fmu)")
    c.add_argument("--source", default=None, help="Modelica package folder (default fmus/TeaPlucking)")
    c.set_defaults(func=_fmu_check)

    m = sub.add_parser("measure-k", help="measure a branch's stiffness as the robot does (paper III-A)",
                       epilog="examples: tea-cosim measure-k --k 300 ; tea-cosim measure-k --seed 4")
    m.add_argument("--k", type=_positive_float, default=None,
                   help="branch stiffness of the plant (N/m); default: a leaf drawn from the population")
    m.add_argument("--seed", type=_seed, default=0, help="seed of the leaf and the sensor noise")
    m.add_argument("--averaging", type=_positive_float, default=1.0, help="averaging time before and after (s)")
    m.add_argument("--lift", type=_positive_float, default=0.01, help="lift (m), force-limited")
    m.set_defaults(func=_measure_k)

    def model_options(p):
        p.add_argument("--seed", type=_seed, default=0, help="seed of the simulated teachers (and the run)")
        p.add_argument("--strategy", default="probabilistic", choices=sorted(STRATEGIES), help="how to make the motion")

    g = sub.add_parser("generate", help="write a motion for a measured stiffness as 10 Hz waypoints (CSV)",
                       epilog="example: tea-cosim generate --k 320 --strategy probabilistic --out motion.csv")
    g.add_argument("--k", type=_positive_float, required=True, help="measured branch stiffness (N/m)")
    g.add_argument("--out", required=True, help="CSV file to write (the demonstration format, 10 Hz)")
    g.add_argument("--demos", default=None, help="learn from this folder of CSV demonstrations instead")
    model_options(g)
    g.set_defaults(func=_generate)

    lr = sub.add_parser("learn", help="learn primitives and T(k) from a folder of your own CSV demonstrations",
                        epilog="example: tea-cosim learn my_logs/ --k 150 --k 600 --out-dir motions/")
    lr.add_argument("directory", help="folder of *.csv demonstrations (see tea_cosim.demos for the format)")
    lr.add_argument("--k", type=_positive_float, action="append", help="write a motion for this k (repeatable)")
    lr.add_argument("--out-dir", default=None, help="where to write the motions")
    model_options(lr)
    lr.set_defaults(func=_learn)

    e = sub.add_parser("experiment", help="the plucking experiment: every strategy on the same leaves",
                       epilog="example: tea-cosim experiment --trials 20 --workers 2 --out results/trials.csv")
    e.add_argument("--trials", type=_positive_int, default=20, help="leaves (each meets every strategy)")
    e.add_argument("--workers", type=int, default=0, choices=range(0, 65), metavar="N",
                   help="Dask workers on this machine (0: serial)")
    e.add_argument("--scheduler", default=None, help="address of a Dask scheduler, e.g. tcp://host:8786")
    e.add_argument("--out", default=None, help="CSV file for the trial table (a .json beside it records the run)")
    e.add_argument("--demos", default=None, help="learn from this folder of CSV demonstrations instead")
    e.add_argument("--progress", action="store_true", help="show a progress bar")
    e.add_argument("--seed", type=_seed, default=0, help="seed of the teachers, leaves and sensors")
    e.set_defaults(func=_experiment)

    s = sub.add_parser("study", help="execute every notebook with papermill into results/",
                       epilog="example: tea-cosim study --fast 1 --set seed=3 --set n_trials=50")
    s.add_argument("--fast", type=int, choices=(0, 1), default=0, help="small parameters for a quick run")
    s.add_argument("--out", default=None, help="output folder (default results/)")
    s.add_argument("--no-benchmarks", action="store_true", help="skip the benchmarks")
    s.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="a notebook parameter for every notebook that declares it, e.g. --set seed=3 --set n_trials=50")
    s.set_defaults(func=_study)

    from .world import WORLD_NAMES

    t = sub.add_parser("teach", help="the simulated teachers' demonstrations as CSV files, with a manifest",
                       epilog="example: tea-cosim teach --out demos/ --seed 3 --world calibrated")
    t.add_argument("--out", required=True, help="a new (or empty) folder for low_*.csv, high_*.csv, mid_*.csv")
    t.add_argument("--seed", type=_seed, default=0, help="seed of the teachers, leaves and sensors")
    t.add_argument("--world", default=None, help=f"one of {', '.join(WORLD_NAMES)} or a world .json file")
    t.set_defaults(func=_teach)

    cw = sub.add_parser("check-world", help="measure the calibration targets; exit 1 when one fails",
                        epilog="example: tea-cosim check-world --seed 2")
    cw.add_argument("--seed", type=_seed, default=0, help="teach seed")
    cw.add_argument("--world", default=None, help=f"one of {', '.join(WORLD_NAMES)} or a world .json file")
    cw.add_argument("--measure", type=_positive_int, default=100, help="population leaves measured (M1)")
    cw.add_argument("--mechanisms", type=_positive_int, default=40, help="population leaves for P1")
    cw.set_defaults(func=_check_world)

    ca = sub.add_parser("calibrate", help="fit the world's free parameters to the targets (minutes)",
                        epilog="example: tea-cosim calibrate --base uncalibrated --out /tmp/world.json")
    ca.add_argument("--base", default="uncalibrated", help="world to start from (its structure is kept)")
    ca.add_argument("--seeds", type=_seed, nargs="+", default=[0, 1], help="teach seeds of the objective")
    ca.add_argument("--evaluations", type=_positive_int, default=60, help="budget of objective evaluations")
    ca.add_argument("--random-state", type=_seed, default=0, help="seed of the initial simplex")
    ca.add_argument("--free", nargs="+", default=None, metavar="NAME",
                    help="free parameters to fit, by name (default: all of calibration.FREE_PARAMETERS)")
    ca.add_argument("--workers", type=_positive_int, default=1, help="processes per evaluation (same result)")
    ca.add_argument("--out", default=None, help="world JSON to write (default: the package's calibrated world)")
    ca.set_defaults(func=_calibrate)
    return parser


def main(argv=None):
    """Run the command line; returns the exit code.

    Parameters
    ----------
    argv : list of str, optional
        The command-line arguments, without the program name. ``None`` (the
        default) lets :mod:`argparse` read ``sys.argv[1:]``.

    Returns
    -------
    int
        ``EXIT_OK`` (0) on success, ``EXIT_ERROR`` (1) when the command raised
        a :class:`TeaCosimError` or an :class:`OSError`, ``EXIT_INTERRUPTED`` (130)
        after Ctrl-C and ``EXIT_TERMINATED`` (143) after SIGTERM. Usage errors are
        reported by :mod:`argparse`, which raises :class:`SystemExit` with
        code 2 (``EXIT_USAGE``).
    """
    from ._signals import Terminated, terminate_as_interrupt

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with terminate_as_interrupt():  # SIGTERM unwinds like Ctrl-C: staging and temporary folders are removed
            args.func(args)
    except KeyboardInterrupt as exc:
        print(f"tea-cosim: {'terminated' if isinstance(exc, Terminated) else 'interrupted'}", file=sys.stderr)
        return EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    except TeaCosimError as exc:
        print(f"tea-cosim: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as exc:
        print(f"tea-cosim: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
