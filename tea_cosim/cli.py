"""The ``tea-cosim`` command.

Examples
--------
.. code-block:: console

    $ tea-cosim fmu build            # fmus/TeaPlucking/*.mo -> fmus/LeafOnBranch.fmu
    $ tea-cosim fmu check            # exit 1 when the FMU is missing, invalid or stale
    $ tea-cosim study --fast 1       # every notebook, executed into results/
"""

import argparse
import sys

from .errors import TeaCosimError

__all__ = ["main", "build_parser"]

EXIT_OK, EXIT_ERROR, EXIT_USAGE = 0, 1, 2


def _fmu_build(args):
    from .modelica import build_fmu

    path = build_fmu(source_dir=args.source, out=args.out)
    print(f"built {path}")


def _fmu_check(args):
    from .modelica import check_fmu

    stamp = check_fmu(fmu=args.fmu, source_dir=args.source)
    print(f"ok: {args.fmu or 'fmus/LeafOnBranch.fmu'} matches its Modelica sources "
          f"(sha256 {stamp['modelica_sha256'][:12]}, built {stamp['built']})")


def _study(args):
    from .study import run_study

    run_study(out_dir=args.out, fast=bool(args.fast), benchmarks=not args.no_benchmarks)


def build_parser():
    """The argument parser of ``tea-cosim`` (exposed for the documentation test)."""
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
    b.set_defaults(func=_fmu_build)
    c = fmu_sub.add_parser("check", help="fail when the FMU is missing, invalid or stale",
                           epilog="example: tea-cosim fmu check || tea-cosim fmu build")
    c.add_argument("--fmu", default=None, help="FMU to check (default fmus/LeafOnBranch.fmu)")
    c.add_argument("--source", default=None, help="Modelica package folder (default fmus/TeaPlucking)")
    c.set_defaults(func=_fmu_check)
    s = sub.add_parser("study", help="execute every notebook with papermill into results/",
                       epilog="example: tea-cosim study --fast 1")
    s.add_argument("--fast", type=int, choices=(0, 1), default=0, help="small parameters for a quick run")
    s.add_argument("--out", default=None, help="output folder (default results/)")
    s.add_argument("--no-benchmarks", action="store_true", help="skip the benchmarks")
    s.set_defaults(func=_study)
    return parser


def main(argv=None):
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except TeaCosimError as exc:
        print(f"tea-cosim: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
