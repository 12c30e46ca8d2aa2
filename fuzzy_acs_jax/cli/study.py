"""``fuzzy-acs study run`` and ``fuzzy-acs study report``."""
from __future__ import annotations

import os
import sys

from .. import study as study_lib
from ..study import SpecError, load_spec, plot_report, report, resolve
from .checks import _check_output
from .parser import PLOT_FORMATS, _UsageError, build_parser
from .rendezvous import gather_peers, meet_coordinator


def _cmd_study(args) -> int:
    if args.study_command is None:
        build_parser().parse_args(["study", "--help"])
        return 0

    try:
        if args.study_command == "report":
            return _study_report(args, study_lib)
        return _study_run(args, study_lib)
    except (_UsageError, SpecError, study_lib.StudyError, ValueError) as err:
        print(f"fuzzy-acs study {args.study_command}: error: {err}", file=sys.stderr)
        return 2


def _study_run(args, study_lib) -> int:
    import jax


    dist = (args.coordinator, args.num_processes, args.process_id)
    if any(v is not None for v in dist) and not all(v is not None for v in dist):
        raise _UsageError("--coordinator, --num-processes and --process-id go together")
    if args.coordinator is not None and args.process_id >= args.num_processes:
        raise _UsageError(f"--process-id must be < --num-processes ({args.num_processes}), got {args.process_id}")
    _check_output("--out", os.path.join(args.out, "study.json"))
    spec = load_spec(args.spec)
    if args.devices is not None and jax.config.jax_platforms in (None, "", "cpu"):
        try:  # on CPU, N host devices; must come before the backend starts
            jax.config.update("jax_num_cpu_devices", max(args.devices, jax.config.jax_num_cpu_devices))
        except RuntimeError:
            pass
    if args.coordinator is not None or args.distributed:  # before anything starts JAX's backend
        _join(args, jax)
    study = resolve(spec)  # every check before anything compiles

    def log(line):
        print(f"fuzzy-acs study run: warning: {line}", file=sys.stderr)
    res = study_lib.run_study(study, args.out, memory_gb=args.memory_gb or study_lib.DEFAULT_MEMORY_GB,
                              devices=args.devices, progress=not args.quiet, max_chunks=args.max_chunks,
                              strict=args.strict, log=log)
    if not args.quiet:
        state = "finished" if res.finished else "not finished (rerun the same command to resume)"
        print(f"study {spec.name!r}: {state}; this process ran {res.chunks_run} chunks ({res.colonies} colonies) "
              f"in {res.wall_s:.1f} s, {res.compiles} compiles ({res.compile_s:.1f} s); "
              f"{res.chunks_skipped} chunks were already done -> {res.folder}")
    return 0


def _join(args, jax) -> None:
    """Meets the other processes (``rendezvous``), then ``jax.distributed.initialize``."""
    if args.coordinator is None:
        where = "the cluster's coordinator (auto-detected)"
    elif args.process_id == 0:
        others = "process 1" if args.num_processes == 2 else f"processes 1-{args.num_processes - 1}"
        where = f"{others} at {args.coordinator} as process 0 of {args.num_processes}"
    else:
        where = f"the coordinator at {args.coordinator} as process {args.process_id} of {args.num_processes}"
    print(f"fuzzy-acs study run: waiting up to {args.coordinator_timeout} s for {where} (--coordinator-timeout)",
          file=sys.stderr, flush=True)
    if args.coordinator is not None and args.process_id == 0:
        gather_peers(args.coordinator, args.num_processes, args.coordinator_timeout)
    elif args.coordinator is not None:
        meet_coordinator(args.coordinator, args.process_id, args.coordinator_timeout)
    try:
        jax.distributed.initialize(args.coordinator, num_processes=args.num_processes,
                                   process_id=args.process_id, initialization_timeout=args.coordinator_timeout)
    except Exception as err:  # jaxlib raises its own runtime error on a timeout
        raise _UsageError(f"could not join the coordinator at {args.coordinator or '(auto-detected)'} within "
                          f"{args.coordinator_timeout} s ({str(err).splitlines()[0][:120]}); start process 0 "
                          "first, check HOST:PORT, or raise --coordinator-timeout") from None


def _study_report(args, study_lib) -> int:

    if args.plot is not None:
        ext = os.path.splitext(args.plot)[1].lower().lstrip(".")
        if ext not in PLOT_FORMATS:
            raise _UsageError(f"--plot {args.plot!r}: use one of " + " ".join("." + f for f in PLOT_FORMATS))
        _check_output("--plot", args.plot)
    by = [c.strip() for c in args.by.split(",") if c.strip()]
    df = study_lib.load_results(args.folder, allow_partial=args.partial)
    if df.empty:
        raise _UsageError(f"{args.folder}: no finished chunk yet")
    print(report(df, by))
    if args.plot:
        plot_report(df, by, args.plot)
    return 0
