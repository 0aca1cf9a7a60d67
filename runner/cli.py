"""`groundstation scenario ...`: run a scenario file end to end and report what happened.

The `groundstation` command finds this sub-command through the entry point group
`groundstation.commands` (pyproject.toml), so the ground station never imports
the runner (docs/architecture.md).

    groundstation scenario run FILE [--planner polar|paper|baseline] [--seed N] [--json OUT]
                                    [--report DIR] [--rerun [FILE]] [--in-process]
    groundstation scenario check FILE...
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import uuid
from pathlib import Path
from typing import Any

from sailcommon.cliutil import Parser, number

__all__ = ["register", "main"]

_CONVENTIONS = (
    "Scenario files are TOML in local metres East/North of home (docs/scenarios.md); their wind is m/s @ degrees "
    "it blows toward, counter-clockwise from East, as the seed paper and `sitl --wind` give it (wind_from: compass "
    "degrees it comes from, as `sitl --wind-from`); outputs give the wind as compass degrees from, labelled."
)


def register(commands: Any) -> None:
    """Add `scenario` to the groundstation command's sub-commands."""
    from runner.scenario import PLANNERS

    scenario = commands.add_parser(
        "scenario",
        help="run a scenario end to end (sitl + autopilot + this ground station) and report",
        description="Scenarios: a world, a mission and what counts as a pass, run through the real processes "
        "over MAVLink (or in one process) with a result in numbers and a figure. " + _CONVENTIONS,
    )
    actions = scenario.add_subparsers(dest="action", metavar="ACTION", required=True, parser_class=Parser)
    run = actions.add_parser(
        "run",
        help="run FILE and report the result",
        description="Start sitl and autopilot as child processes on free loopback ports, in lockstep; upload "
        "the fence and mission, arm, AUTO; follow until the last waypoint is reached or the time runs out; "
        "stop the children; print the result. Exit 0 when the scenario's pass criteria hold, 1 when not, "
        "2 for a bad file or option. " + _CONVENTIONS,
    )
    run.add_argument("file", type=Path, metavar="FILE", help="the scenario (.toml)")
    run.add_argument("--planner", choices=PLANNERS, help="override the scenario's planner")
    run.add_argument("--seed", type=number("seed", minimum=0, integer=True), help="override the scenario's seed")
    run.add_argument("--json", metavar="OUT", help="write the result as JSON to OUT ('-': stdout, nothing else)")
    run.add_argument("--report", type=Path, metavar="DIR", help="write DIR/NAME.json, DIR/NAME.png (and the recording)")
    run.add_argument(
        "--rerun",
        nargs="?",
        const="",
        metavar="FILE",
        help="record the run for the Rerun viewer: FILE.rrd (the vehicle) and FILE.truth.rrd (the simulator's "
        "truth); without FILE, DIR/NAME.rrd of --report",
    )
    run.add_argument(
        "--in-process",
        action="store_true",
        help="run the same vehicle core against the same world in one loop, no sockets (faster; same result)",
    )
    run.add_argument(
        "--sim-port",
        type=_port,
        default=0,
        help="UDP port of the simulator link (default 0: a free one)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(plugin_handler=_run)
    sweep = actions.add_parser(
        "sweep",
        help="run a sweep: a base scenario with axes to vary, on all cores, into one table",
        description='Expand SPEC (a sweep file, docs/scenarios.md "Sweeps") into runs and run them on a local '
        "pool of processes, or on Ray when given an address (--address, or RAY_ADDRESS set); each finished run "
        "is appended to DIR/runs.jsonl, and DIR/runs.csv and DIR/runs.parquet are written again. Started again "
        "over the same DIR, a sweep skips the runs it has (crashed runs are run again). Exit 0 when every run "
        "finished, 1 when some crashed, 2 for a bad file or option.",
    )
    sweep.add_argument("spec", type=Path, metavar="SPEC", help="the sweep file (.toml)")
    sweep.add_argument("--out", type=Path, required=True, metavar="DIR", help="where the table and report go")
    sweep.add_argument(
        "--workers",
        type=number("workers", minimum=1, integer=True),
        help="runs at a time (default: all cores; on Ray, as many as the cluster takes)",
    )
    sweep.add_argument(
        "--address",
        metavar="ADDR",
        help="run on Ray (pip install 'sailsitl[cluster]'): auto (the cluster this machine is part of), HOST:PORT "
        "(a head node), ray://HOST:PORT (Ray client), or local (a private instance for this sweep). Default: "
        "RAY_ADDRESS if set, else the local pool",
    )
    sweep.add_argument(
        "--in-process", action="store_true", help="each run in its worker's own loop, no sockets (faster; same result)"
    )
    sweep.add_argument(
        "--only", action="append", default=[], metavar="RUN_ID", help="run (again) just this run of the sweep"
    )
    sweep.set_defaults(plugin_handler=_sweep)
    check = actions.add_parser("check", help="check scenario and sweep files without running them")
    check.add_argument("files", type=Path, nargs="+", metavar="FILE")
    check.set_defaults(plugin_handler=_check)


def main(argv: list[str] | None = None) -> int:
    """`python -m runner ...`: the same as `groundstation scenario ...`."""
    parser = Parser(prog="python -m runner", description=__doc__.split("\n\n")[0])
    register(parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=Parser))
    args = parser.parse_args(argv)
    return args.plugin_handler(args)


def _sweep(args: argparse.Namespace) -> int:
    from runner.sweep import SweepError, load_sweep, run_sweep

    try:
        sweep = load_sweep(args.spec)
    except SweepError as err:
        print(f"groundstation: {err}", file=sys.stderr)
        return 2
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        problems = (_unwritable(args.out / name) for name in ("runs.jsonl", "runs.csv", "runs.parquet", "report.md"))
        problem = next(filter(None, problems), None)
    except OSError as err:
        problem = err.strerror or str(err)
    if problem:
        print(f"groundstation: --out {args.out}: {problem}", file=sys.stderr)
        return 2
    from runner.sweep_progress import progress_for_stderr
    from runner.sweep_ray import ray_address
    from runner.sweep_report import write_report
    from runner.sweep_spec import replay_text

    workers = None if args.workers is None else int(args.workers)
    address = ray_address(args.address, os.environ)
    if address == "":
        print("groundstation: --address: empty (give auto, HOST:PORT, ray://HOST:PORT or local)", file=sys.stderr)
        return 2
    # SIGTERM as Ctrl-C: the workers (and their sitl and autopilot) are stopped, the table kept.
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        rows = run_sweep(
            sweep,
            args.out,
            workers=workers,
            in_process=args.in_process,
            only=args.only,
            address=address,
            progress=progress_for_stderr(),
        )
    except SweepError as err:
        print(f"groundstation: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            f"groundstation: sweep interrupted; the finished runs are in {args.out / 'runs.jsonl'}: "
            "the same command again goes on from there",
            file=sys.stderr,
        )
        return 130
    runs = {run.run_id: run for run in sweep.runs}
    report = write_report(rows, args.out, spec=str(args.spec), replay=lambda run_id: replay_text(sweep, runs[run_id]))
    crashed = sum(row["status"] != "ok" for row in rows)
    print(
        f"{len(rows)} runs in {args.out / 'runs.csv'} and runs.parquet: {len(rows) - crashed} finished, {crashed} crashed; {report}"
    )
    return 1 if crashed else 0


def _check(args: argparse.Namespace) -> int:
    from runner.scenario import ScenarioError, load_scenario, wind_words

    bad = 0
    for path in args.files:
        try:
            if _is_sweep_file(path):
                from runner.sweep import SweepError, load_sweep

                try:
                    sweep = load_sweep(path)
                except SweepError as err:
                    raise ScenarioError(str(err)) from None
                print(f"{path}: ok: a sweep of {len(sweep.runs)} runs over {', '.join(n for n, _ in sweep.axes)}")
                continue
            scenario = load_scenario(path)
        except ScenarioError as err:
            print(f"groundstation: {err}", file=sys.stderr)
            bad += 1
            continue
        count = len(scenario.waypoints_xy_m)
        print(
            f"{path}: ok: {scenario.name!r}, {count} waypoint{'' if count == 1 else 's'}, wind {wind_words(scenario.environment)}"
        )
    return 2 if bad else 0


def _is_sweep_file(path: Path) -> bool:
    """A sweep file has a [base] table, which no scenario file has (checked as TOML by the reader after)."""
    import tomllib

    from groundstation.formats import PlanFileError, read_text_file

    try:
        return "base" in tomllib.loads(read_text_file(path, what="a scenario or sweep file"))
    except (PlanFileError, tomllib.TOMLDecodeError):
        return False


def _run(args: argparse.Namespace) -> int:
    from runner.scenario import ScenarioError, load_scenario

    try:
        scenario = load_scenario(args.file).with_changes(
            planner=args.planner, seed=None if args.seed is None else int(args.seed)
        )
    except ScenarioError as err:
        print(f"groundstation: {err}", file=sys.stderr)
        return 2
    if args.rerun == "" and args.report is None:
        print("groundstation: --rerun without FILE needs --report DIR (the recording goes there)", file=sys.stderr)
        return 2
    if args.in_process and args.sim_port:
        print("groundstation: --sim-port has no meaning with --in-process (no sockets)", file=sys.stderr)
        return 2
    for option, target in (("--json", args.json), ("--rerun", args.rerun)):
        problem = _unwritable(Path(target)) if target not in (None, "", "-") else None
        if problem:
            print(f"groundstation: {option} {target}: {problem}", file=sys.stderr)
            return 2
    stem = args.file.stem
    if args.report is not None:
        try:
            args.report.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            print(f"groundstation: cannot make the report folder {args.report}: {err}", file=sys.stderr)
            return 2
    rerun_path = None
    if args.rerun is not None:
        rerun_path = Path(args.rerun) if args.rerun else args.report / f"{stem}.rrd"
    to_stdout = args.json == "-"
    quiet = args.quiet or to_stdout or not sys.stderr.isatty()
    # SIGTERM as Ctrl-C: the children are stopped on the way out either way.
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        record = _execute(
            scenario, in_process=args.in_process, rerun=rerun_path, sim_port=int(args.sim_port), quiet=quiet
        )
    except KeyboardInterrupt:
        print("groundstation: scenario interrupted; the simulator and the autopilot are stopped", file=sys.stderr)
        return 130
    from runner.metrics import summarise

    outcome = summarise(scenario, record)
    if rerun_path is not None:
        outcome["recording"] = [str(rerun_path), str(_truth_path(rerun_path))]
    text = json.dumps(outcome, indent=2, allow_nan=False)
    try:
        _write_outputs(args, scenario, record, outcome, text, stem=stem, rerun_path=rerun_path, to_stdout=to_stdout)
    except OSError as err:
        print(f"groundstation: cannot write {err.filename or ''}: {err.strerror or err}", file=sys.stderr)
        return 1
    return 0 if outcome["passed"] else 1


def _write_outputs(args, scenario, record, outcome, text: str, *, stem: str, rerun_path, to_stdout: bool) -> None:
    if to_stdout:
        print(text)
    else:
        print(_summary_line(outcome))
        if args.json:
            Path(args.json).write_text(text + "\n")
    if rerun_path is not None and not to_stdout:
        print(f"recording: {rerun_path} (the vehicle's belief), {_truth_path(rerun_path)} (the simulator's truth)")
    if args.report is not None:
        from runner.report import write_figure

        (args.report / f"{stem}.json").write_text(text + "\n")
        figure = write_figure(args.report / f"{stem}.png", scenario=scenario, record=record, result=outcome)
        if not to_stdout:
            print(f"report: {args.report / f'{stem}.json'}, {figure}")


def _execute(scenario, *, in_process: bool, rerun: Path | None, sim_port: int, quiet: bool):
    from runner.progress import ProgressBar

    recording_id = str(uuid.uuid4()) if rerun is not None else None
    with ProgressBar(scenario, enabled=not quiet) as bar:
        if in_process:
            from runner.in_process import run_in_process

            recording = _vehicle_recording(scenario, rerun, recording_id) if rerun is not None else None
            try:
                record = run_in_process(scenario, progress=bar.update, recording=recording)
            finally:
                if recording is not None:
                    recording.close()
        else:
            from runner.processes import run_processes

            record = run_processes(
                scenario,
                progress=bar.update,
                rerun_sink=f"save:{rerun}" if rerun is not None else None,
                rerun_id=recording_id,
                sim_port=sim_port,
            )
    if rerun is not None:
        _record_truth(scenario, record, rerun, recording_id)
    return record


def _interrupt(_signum: int, _frame: Any) -> None:
    # Once: a second Ctrl-C or SIGTERM must not cut short the stopping of the children.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt


def _port(text: str) -> int:
    value = int(number("port", minimum=0, integer=True)(text))
    if value > 65535:
        raise argparse.ArgumentTypeError(f"a UDP port is 0-65535, got {text!r}")
    return value


def _unwritable(path: Path) -> str | None:
    """Why `path` cannot be written, or None: found before the run, not after it."""
    if path.is_dir():
        return f"{path} is a folder, not a file"
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        return f"its folder {folder} does not exist"
    if not os.access(folder, os.W_OK):
        return f"its folder {folder} is not writable"
    return None


def _truth_path(rerun: Path) -> Path:
    return rerun.with_name(rerun.stem + ".truth.rrd")


def _properties(scenario) -> dict[str, str]:
    from runner.scenario import wind_words

    return {
        "scenario": scenario.name,
        "planner": scenario.planner,
        "wind": wind_words(scenario.environment),
        "seed": str(scenario.environment.seed),
    }


def _vehicle_recording(scenario, rerun: Path, recording_id: str | None):
    from autopilot.recording import RECORDING_APPLICATION_ID, VehicleRecording
    from sailcommon.recording import Recorder

    return VehicleRecording(
        Recorder(
            f"save:{rerun}",
            application_id=RECORDING_APPLICATION_ID,
            recording_id=recording_id,
            properties=_properties(scenario),
        )
    )


def _record_truth(scenario, record, rerun: Path, recording_id: str | None) -> None:
    """The simulator's truth beside the vehicle's belief: FILE.truth.rrd under the same recording id, in
    the vehicle's frame (its origin is where its first GPS fix put it: the first plan's offset tells)."""
    from runner.record import TRUTH_COLUMNS
    from runner.truth_recording import TruthRecorder
    from sailcommon.recording import Recorder

    recorder = TruthRecorder(
        Recorder(
            f"save:{_truth_path(rerun)}",
            application_id="sailsitl",
            recording_id=recording_id,
            properties=_properties(scenario),
            boat_path="world/map/truth",
            wind_path="world/map/truth/wind",
        ),
        # The recorder wants the simulator's home in the vehicle's frame.
        offset_xy_m=(-record.vehicle_origin_xy_m[0], -record.vehicle_origin_xy_m[1]),
    )
    try:
        for row in record.truth:
            recorder.record(float(row[0]), row[1 : len(TRUTH_COLUMNS)])
    finally:
        recorder.close()


def _summary_line(outcome: dict[str, Any]) -> str:
    head = "PASS" if outcome["passed"] else "FAIL"
    if outcome["reached"]:
        what = f"reached the target in {outcome['time_to_target_s']:.1f} s"
    else:
        what = f"did not reach the target ({outcome['final_distance_m']} m to go after {outcome['sim_time_s']:.1f} s)"
    parts = [
        f"{head} {outcome['scenario']} [{outcome['planner']}, seed {outcome['seed']}, {outcome['backend']}]: {what}",
        f"{outcome['tacks']} tacks",
        f"path {outcome['path_length_m']:.1f} m",
    ]
    if outcome["min_clearance_m"] is not None:
        parts.append(f"min clearance {outcome['min_clearance_m']:.2f} m")
    solve = outcome["planner_solve_ms"]
    if solve:
        parts.append(f"plans {solve['count']}: median {solve['median']:.1f} ms, max {solve['max']:.1f} ms")
    parts.append(f"wall {outcome['wall_time_s']:.1f} s")
    line = "; ".join(parts)
    for failure in outcome["failures"]:
        line += f"\n  - {failure}"
    return line
