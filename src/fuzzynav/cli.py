"""The ``fuzzynav`` command line.

Only the standard library is imported at start-up; each command imports what it needs, so
``fuzzynav --help`` answers at once.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from fuzzynav import __version__

EXIT_INPUT_ERROR = 2
EXIT_INTERNAL_ERROR = 1


class Console:
    """Progress on standard error (silenced by ``--quiet``); results on standard output.

    Each command says how many stages it has (:meth:`expect`); every :meth:`progress` call then
    draws a bar of the stages already done, the elapsed time and what is starting now.
    """

    BAR = 20

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self._start = time.perf_counter()
        self._total = 0
        self._done = 0
        self._last_samples = -math.inf

    def expect(self, stages: int) -> None:
        """Announce how many :meth:`progress` stages are coming."""
        self._total, self._done = stages, 0

    def progress(self, stage: str) -> None:
        self._done += 1
        if self.quiet:
            return
        elapsed = time.perf_counter() - self._start
        if self._total:
            filled = round(self.BAR * min(self._done - 1, self._total) / self._total)
            bar = f"[{'#' * filled}{'.' * (self.BAR - filled)}] {self._done}/{self._total} "
        else:
            bar = ""
        print(f"{bar}{elapsed:6.1f} s  {stage}", file=sys.stderr, flush=True)

    def result(self, text: str) -> None:
        print(text, flush=True)

    # the fuzzynav.pipeline.Progress a run reports to
    def stage(self, text: str) -> None:
        self.progress(text)

    def note(self, text: str) -> None:
        self.result(f"note: {text}")

    def samples(self, done: int, total: int, per_second: float) -> None:
        """Samples estimated so far: a line every few seconds, overwritten on a terminal."""
        now = time.perf_counter()
        if self.quiet or (now - self._last_samples < 2.0 and done < total):
            return
        self._last_samples = now
        share = min(1.0, done / total) if total else 1.0
        filled = round(self.BAR * share)
        print(
            f"  [{'#' * filled}{'.' * (self.BAR - filled)}] {100 * share:3.0f} %  {done:,} "
            f"samples, {per_second / 1e3:,.0f} k samples/s",
            file=sys.stderr,
            flush=True,
        )


def _angles(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not three numbers 'roll,pitch,yaw'"
        ) from None
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not three numbers 'roll,pitch,yaw' (deg)")
    return values  # type: ignore[return-value]


def _add_simulation_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--seed", type=int, default=1, help="run seed: biases, noise, vibration (default 1)"
    )
    parser.add_argument(
        "--sensor-seed",
        type=int,
        default=0,
        help="installation seed: scale factors, misalignment, hard/soft iron, mounting (default 0)",
    )
    parser.add_argument("--rate", type=float, default=20.0, help="IMU rate in Hz (default 20)")
    parser.add_argument(
        "--grade", default="mt9", help="sensor grade: mt9 (default), phone, tactical"
    )


def add_log_options(command: argparse.ArgumentParser) -> None:
    """The input options every command that reads a log shares (issue 9)."""
    command.add_argument(
        "log",
        type=Path,
        help="the log, a file or a folder in any format of docs/formats.md (canonical, a ROS bag, "
        "a phone export, KITTI OXTS, a CSV with --mapping, ...)",
    )
    command.add_argument(
        "--format",
        default="auto",
        dest="fmt",
        help="auto (default), canonical, sensorlog, generic, rosbag, comma2k19, nuance, kitti, "
        "sensorlogger, phyphox",
    )
    command.add_argument(
        "--reference", type=Path, help="reference table (canonical, generic) or CAN CSV (sensorlog)"
    )
    command.add_argument(
        "--can", type=Path, help="the vehicle's CAN CSV (sensorlog): speed reference"
    )
    command.add_argument("--mapping", type=Path, help="column/unit/axis mapping TOML (generic)")
    for kind, what in (
        ("imu", "sensor_msgs/Imu"),
        ("mag", "sensor_msgs/MagneticField"),
        ("fix", "sensor_msgs/NavSatFix"),
        ("odom", "nav_msgs/Odometry"),
        ("twist", "geometry_msgs/TwistStamped"),
    ):
        command.add_argument(
            f"--{kind}-topic",
            metavar="TOPIC",
            help=f"ROS bag: the {what} topic (default: the busiest of its type)",
        )
    command.add_argument(
        "--mounting",
        help="sensor axes to body FRD: 'x=-z,y=y,z=x', 'roll,pitch,yaw' (deg), or 'auto' "
        "(estimated from the drive)",
    )
    command.add_argument(
        "--acc-unit", help="accelerometer unit in the file (canonical, generic): m/s^2, g"
    )
    command.add_argument(
        "--gyr-unit", help="gyro unit in the file (canonical, generic): rad/s, deg/s"
    )
    command.add_argument(
        "--mag-unit",
        help="magnetometer unit in the file (canonical, generic): uT, T, mT, nT, gauss, mG",
    )
    command.add_argument(
        "--time-unit", help="time unit of a generic log's t: s, ms, us, ns, datetime"
    )
    command.add_argument(
        "--max-gap",
        type=float,
        default=5.0,
        metavar="PERIODS",
        help="largest allowed time step in sample periods (default 5; 0 accepts any)",
    )
    command.add_argument(
        "--trim",
        type=_span,
        metavar="START:END",
        help="keep the samples from START to END seconds after the first (either may be empty)",
    )
    command.add_argument(
        "--no-mag", action="store_true", help="leave the magnetometer out (a dead sensor)"
    )
    command.add_argument(
        "--acc-range",
        type=float,
        metavar="M/S2",
        help="accelerometer full scale: samples beyond it are spikes (default 157 = 16 g)",
    )
    command.add_argument(
        "--gyr-range",
        type=float,
        metavar="RAD/S",
        help="gyro full scale: samples beyond it are spikes (default 34.9 = 2000 deg/s)",
    )
    command.add_argument(
        "--bridge-spikes",
        action="store_true",
        help="replace isolated samples beyond the ranges by their neighbours (and say so)",
    )


def _span(text: str) -> tuple[float, float]:
    start, sep, end = text.partition(":")
    try:
        if not sep:
            raise ValueError
        span = (float(start) if start.strip() else 0.0, float(end) if end.strip() else float("inf"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not START:END in seconds") from None
    if not span[0] < span[1] or span[0] < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: START must be ≥ 0 and below END")
    return span


def _add_overwrite_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a previous run's --out directory (otherwise an existing one is refused)",
    )


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fuzzynav",
        description=(
            "Drift-free land-vehicle attitude, forward speed and dead reckoning from low-cost MEMS "
            "sensors (Wang & Gao's fuzzy expert-rule fusion), with a drive simulator."
        ),
    )
    parser.add_argument("--version", action="version", version=f"fuzzynav {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS
    )
    common.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS
    )
    add_parser = commands.add_parser

    def command(name: str, **kwargs) -> argparse.ArgumentParser:
        return add_parser(name, parents=[common], **kwargs)

    commands.add_parser = command  # type: ignore[method-assign]

    sim = commands.add_parser(
        "simulate",
        help="simulate a drive: imu.csv, reference.csv, truth.csv, scenario.toml",
        description="Simulate a land-vehicle drive with truth, sensor errors and a GNSS reference.",
    )
    source = sim.add_mutually_exclusive_group()
    source.add_argument(
        "--scenario", default=None, help="named scenario (see 'fuzzynav scenarios'); default paper"
    )
    source.add_argument("--segments", type=Path, help="your own segment table (.toml or .csv)")
    _add_simulation_options(sim)
    sim.add_argument(
        "--mounting",
        type=_angles,
        default=(0.0, 0.0, 0.0),
        metavar="R,P,Y",
        help="sensor attitude in the vehicle, roll,pitch,yaw in deg (default 0,0,0)",
    )
    sim.add_argument(
        "--random-mounting",
        type=float,
        default=0.0,
        metavar="DEG",
        help="add a random mounting error of up to ±DEG per angle (from the sensor seed)",
    )
    sim.add_argument(
        "--vehicle",
        default=None,
        help="vehicle profile: compact, sedan, van or robot (see 'fuzzynav scenarios'); "
        "default: the scenario's own",
    )
    sim.add_argument("--no-vibration", action="store_true", help="no engine or road vibration")
    sim.add_argument(
        "--no-disturbances", action="store_true", help="no transient magnetic disturbances"
    )
    sim.add_argument(
        "--steering",
        type=float,
        default=0.0,
        metavar="DEG_S",
        help="the driver's lane keeping: yaw-rate std (deg/s) its steering adds at 30 m/s "
        "(the real comma2k19 drive: about 0.17); default 0, straights driven straight",
    )
    sim.add_argument(
        "--dump-scenario",
        type=Path,
        metavar="FILE",
        help="write the segment table as TOML to FILE (a start for your own) and stop",
    )
    sim.add_argument("-o", "--out", type=Path, help="output directory")
    _add_overwrite_option(sim)
    sim.set_defaults(handler=_cmd_simulate, parser=sim)

    scen = commands.add_parser(
        "scenarios",
        help="list the named scenarios and vehicle profiles",
        description="List the simulator's named scenarios.",
    )
    scen.set_defaults(handler=_cmd_scenarios)

    check = commands.add_parser(
        "check",
        help="read and validate a log as run would, and summarise it",
        description="Read a log exactly as 'fuzzynav run' reads it (any format, the same input "
        "options), check it as the estimator would, and summarise it.",
    )
    add_log_options(check)
    check.add_argument("--config", type=Path, help="settings TOML (the estimator's own checks)")
    check.set_defaults(handler=_cmd_check)

    def add_full_rate_option(command: argparse.ArgumentParser) -> None:
        command.add_argument(
            "--full-rate",
            action="store_true",
            help="score against a simulated truth at every sample instead of at 1 Hz (the "
            "paper's DGPS rate)",
        )

    run = commands.add_parser(
        "run",
        help="estimate attitude, speed and track of a log (fused and gyro-only)",
        description="Run the fuzzy expert-rule estimator and the gyro-only baseline on a log; "
        "write estimates.csv, baseline.csv, stops.csv, diagnostics.csv and, with a reference, "
        "metrics.json, errors.csv, track.geojson and track.gpx, and the report; print the key "
        "metrics.",
    )
    add_log_options(run)
    run.add_argument("--calibration", type=Path, help="calibration TOML from 'fuzzynav calibrate'")
    run.add_argument("--config", type=Path, help="settings TOML (see 'fuzzynav settings --dump')")
    run.add_argument("-o", "--out", type=Path, required=True, help="output directory")
    run.add_argument(
        "--mode",
        choices=("smoothed", "online", "closed"),
        default="smoothed",
        help="smoothed (default, the most accurate for a log on disk: the whole log, each "
        "stretch closed on the next stop), online (causal: every estimate final 8 s after its "
        "sample, as 'fuzzynav follow' gives it) or closed (online, each stretch then closed on "
        "the stop it arrives at, one at a time); an online or closed run of a canonical log is "
        "read in parts, in memory that does not grow with the log",
    )
    run.add_argument(
        "--online", dest="mode", action="store_const", const="online", help="--mode online"
    )
    _add_overwrite_option(run)
    add_full_rate_option(run)
    run.set_defaults(handler=_cmd_run)

    cal = commands.add_parser(
        "calibrate",
        help="calibrate the magnetometer (hard/soft iron, eq. 6) and level tilt",
        description="Fit hard and soft iron from a drive with heading diversity, eq. 6 against "
        "the reference course, and the sensor's level tilt at the stops; write a calibration TOML.",
    )
    add_log_options(cal)
    cal.add_argument("--config", type=Path, help="settings TOML (stop detection)")
    cal.add_argument("-o", "--out", type=Path, required=True, help="calibration TOML to write")
    cal.set_defaults(handler=_cmd_calibrate)

    ev = commands.add_parser(
        "evaluate",
        help="score an estimates.csv against a reference",
        description="Score estimates (DESIGN.md's estimates.csv) against a canonical reference "
        "table, or against the reference of the log they came from (any format): heading vs "
        "course while moving, speed, final position, stops.",
    )
    ev.add_argument("estimates", type=Path, help="estimates.csv")
    ev.add_argument(
        "reference",
        type=Path,
        help="reference.csv (t, lat/lon or north/east, speed, course), or the log itself",
    )
    ev.add_argument(
        "--format",
        default="auto",
        dest="fmt",
        help="the log's format when REFERENCE is a log (see 'fuzzynav run --help')",
    )
    ev.add_argument("--mapping", type=Path, help="the log's mapping TOML (generic)")
    ev.add_argument("--can", type=Path, help="the log's CAN CSV (sensorlog)")
    ev.add_argument("--baseline", type=Path, help="baseline.csv to score beside it")
    ev.add_argument(
        "-o", "--out", type=Path, help="directory to write metrics.json and errors.csv to"
    )
    _add_overwrite_option(ev)
    ev.set_defaults(handler=_cmd_evaluate)

    st = commands.add_parser(
        "settings",
        help="print the estimator's settings as TOML",
        description="Print every estimator setting as TOML, with units in comments.",
    )
    st.add_argument("--dump", action="store_true", help="print the defaults (the only action)")
    st.add_argument("--paper", action="store_true", help="the paper's method exactly")
    st.set_defaults(handler=_cmd_settings)

    fol = commands.add_parser(
        "follow",
        help="estimate a log as it is recorded: print each estimate row once it is final",
        description="Read a canonical IMU CSV (t,acc_x..gyr_z[,mag_x..mag_z], SI units) that may "
        "still be growing, or standard input ('-'), and print the online estimate's rows as CSV "
        "the moment each becomes final (the declared latency after its sample, 8 s by default).",
    )
    fol.add_argument("log", help="the IMU CSV to follow, or - for standard input")
    fol.add_argument("--rate", type=float, help="IMU rate in Hz (default: measured from the rows)")
    fol.add_argument("--calibration", type=Path, help="calibration TOML from 'fuzzynav calibrate'")
    fol.add_argument("--config", type=Path, help="settings TOML (see 'fuzzynav settings --dump')")
    fol.add_argument(
        "--idle",
        type=float,
        default=5.0,
        help="a file that has not grown for this long (s) has ended (default 5)",
    )
    fol.add_argument(
        "--closed",
        action="store_true",
        help="close each stretch on the stop it reaches before printing it (mode closed): its "
        "rows come out once 5 s of that stop have",
    )
    fol.set_defaults(handler=_cmd_follow)

    demo = commands.add_parser(
        "demo",
        help="simulate, calibrate and estimate the paper's drive; print the errors",
        description=(
            "Simulate a calibration drive and the paper's test drive of one installation "
            "(sensor seed 0), calibrate on the first, run the fuzzy estimator and the gyro-only "
            "baseline on the second and print their errors against truth beside the paper's."
        ),
    )
    demo.add_argument(
        "-o",
        "--out",
        type=Path,
        default=Path("fuzzynav-demo"),
        help="output directory (default ./fuzzynav-demo; a previous demo there is replaced)",
    )
    add_full_rate_option(demo)
    demo.set_defaults(handler=_cmd_demo)
    return parser


def _cmd_simulate(args: argparse.Namespace, console: Console) -> int:
    from fuzzynav.sim import SimulationSettings, load_scenario, named_scenario, simulate
    from fuzzynav.sim.segments import scenario_to_dict

    scenario = (
        load_scenario(args.segments) if args.segments else named_scenario(args.scenario or "paper")
    )
    if args.dump_scenario:
        import tomli_w

        from fuzzynav.atomic import write_text_atomic

        write_text_atomic(args.dump_scenario, tomli_w.dumps(scenario_to_dict(scenario)))
        console.result(f"wrote {args.dump_scenario}")
        return 0
    if args.out is None:
        raise _UsageError("simulate needs --out DIR (or --dump-scenario FILE)")
    settings = SimulationSettings(
        rate_hz=args.rate,
        grade=args.grade,
        vehicle=args.vehicle,
        seed=args.seed,
        sensor_seed=args.sensor_seed,
        mounting_deg=args.mounting,
        random_mounting_deg=args.random_mounting,
        vibration=not args.no_vibration,
        disturbances=not args.no_disturbances,
        steering_deg_s=args.steering,
    )
    from fuzzynav.outdir import check_output_directory, final_paths, output_directory

    check_output_directory(args.out, args.overwrite)
    console.expect(4)
    drive = simulate(scenario, settings, progress=lambda s: console.progress(f"simulating {s}"))
    console.progress(f"writing {args.out}")
    with output_directory(args.out, overwrite=args.overwrite, command="simulate") as staging:
        files = final_paths(staging, args.out, drive.write(staging))
    console.result(_drive_summary(drive))
    console.result("wrote " + ", ".join(str(f) for f in files))
    return 0


def _drive_summary(drive) -> str:
    stops = drive.stops
    t_end = float(drive.kinematics.t[-1])
    inner = [s for s in stops if s[0] > 0.0 and s[1] < t_end]
    speed = drive.kinematics.speed
    return (
        f"{drive.scenario.name}: {t_end:.1f} s at {drive.settings.rate_hz:g} Hz, "
        f"{drive.distance:.0f} m, max speed {speed.max():.1f} m/s, "
        f"{len(inner)} stops during the drive ({len(stops)} standstills in all), "
        f"{drive.vehicle.name}, grade {drive.settings.grade}, seed {drive.settings.seed}, "
        f"sensor seed {drive.settings.sensor_seed}; "
        f"declination {drive.earth.declination * 57.29578:.2f} deg, "
        f"field {drive.earth.total:.1f} µT ({drive.earth.model})"
    )


def _cmd_scenarios(args: argparse.Namespace, console: Console) -> int:
    from fuzzynav.sim import SCENARIOS, VEHICLES
    from fuzzynav.sim.trajectory import compile_scenario

    for name, build in SCENARIOS.items():
        scenario = build()
        minutes = compile_scenario(scenario).total_duration / 60.0
        console.result(f"{name:12s} {minutes:5.1f} min  {scenario.description}")
    console.result("vehicles (--vehicle):")
    for name, profile in VEHICLES.items():
        console.result(f"{name:12s} {profile.max_speed:5.1f} m/s  {profile.description}")
    return 0


def _cmd_check(args: argparse.Namespace, console: Console) -> int:
    from fuzzynav.estimator import check_estimable

    log, _ = _read(args, console)
    check_estimable(log, _settings(args.config))
    console.result(f"{args.log}: OK: {log!r}")
    if log.metadata.description:
        console.result(f"read: {log.metadata.description}")
    return 0


def _cmd_demo(args: argparse.Namespace, console: Console) -> int:
    from fuzzynav.outdir import check_output_directory, final_paths, output_directory
    from fuzzynav.pipeline import demo

    check_output_directory(args.out, overwrite=True)  # a previous demo is replaced
    console.expect(5)
    done = demo(full_rate=args.full_rate, progress=console)
    with output_directory(args.out, overwrite=True, command="demo") as out:
        files = done.write(out, progress=console)
        report = final_paths(out, args.out, [f for f in files if f.name == "report.html"])
    drive, result, compared, stops = done.drive, done.result, done.compared, done.stops
    fused, base = done.truth_scores
    t = drive.truth["t"].to_numpy()
    rows = [
        ("heading error mean", "deg", fused.heading_mean_deg, base.heading_mean_deg, -0.09),
        ("heading error std", "deg", fused.heading_std_deg, base.heading_std_deg, 1.677),
        ("speed error mean", "m/s", fused.speed_mean, base.speed_mean, -0.127),
        ("speed error std", "m/s", fused.speed_std, base.speed_std, 0.639),
        ("final 2D position error", "m", fused.final_position, base.final_position, 50.0),
        ("pitch error std", "deg", fused.pitch_std_deg, base.pitch_std_deg, float("nan")),
    ]
    console.result(
        f"paper scenario ({t[-1]:.0f} s, {fused.distance:.0f} m), mt9 grade, errors vs truth "
        f"{compared}; calibrated on a separate calibration drive of the same installation"
    )
    console.result(f"{'':26s}{'fused':>10s}{'gyro only':>12s}{'paper':>9s}")
    for label, unit, a, b, paper in rows:
        paper_text = f"{paper:>9.3g}" if paper == paper else f"{'-':>9s}"
        console.result(f"{label + ' (' + unit + ')':26s}{a:>10.3f}{b:>12.3f}{paper_text}")
    console.result(f"stops: {stops.summary()}")
    for note in result.notes:
        console.result(f"note: {note}")
    console.result(
        f"wrote the drives, calibration.toml, the estimates, metrics.json and errors.csv "
        f"under {args.out}"
    )
    if report:
        console.result(f"report: {report[0]}")
    return 0


def _read_options(args: argparse.Namespace):
    """The input options of ``add_log_options`` as :class:`fuzzynav.pipeline.ReadOptions`."""
    from fuzzynav.pipeline import ReadOptions
    from fuzzynav.readers import Topics

    return ReadOptions(
        fmt=args.fmt,
        reference=args.reference,
        can=args.can,
        mapping=args.mapping,
        mounting=args.mounting,
        topics=Topics(
            imu=args.imu_topic,
            mag=args.mag_topic,
            fix=args.fix_topic,
            odom=args.odom_topic,
            twist=args.twist_topic,
        ),
        units={
            "t": args.time_unit,
            "acc": args.acc_unit,
            "gyr": args.gyr_unit,
            "mag": args.mag_unit,
        },
        max_gap_periods=args.max_gap if args.max_gap > 0 else None,
        magnetometer=not args.no_mag,
        trim=args.trim,
        ranges=_ranges(args),
        bridge_spikes=args.bridge_spikes,
    )


def _read(args: argparse.Namespace, console: Console):
    """Read the log; ``--mounting auto`` estimates the mounting from the drive and applies it.

    Returns the log and the estimated ``C_bs`` (None unless ``auto``).
    """
    from fuzzynav.pipeline import read_mounted

    log, c_bs, notes = read_mounted(
        args.log, _read_options(args), _settings(getattr(args, "config", None)), console
    )
    for note in notes:
        console.result(note)
    return log, c_bs


def _ranges(args: argparse.Namespace):
    from dataclasses import replace

    from fuzzynav.sensorlog import SensorRanges

    ranges = SensorRanges()
    for name in ("acc", "gyr"):
        value = getattr(args, f"{name}_range")
        if value is not None:
            if not value > 0:
                raise _UsageError(f"--{name}-range {value:g}: must be above 0")
            ranges = replace(ranges, **{name: value})
    return ranges


def _settings(path: Path | None):
    from fuzzynav.estimator import EstimatorSettings

    return EstimatorSettings.load(path) if path is not None else EstimatorSettings()


def _metrics_table(evaluation) -> list[str]:
    rows = [
        ("heading error mean", "deg", "heading_mean_deg"),
        ("heading error std", "deg", "heading_std_deg"),
        ("heading error RMS", "deg", "heading_rms_deg"),
        ("speed error mean", "m/s", "speed_mean"),
        ("speed error std", "m/s", "speed_std"),
        ("final 2D position error", "m", "final_position"),
        ("final position / distance", "%", "final_position_percent"),
    ]
    fused = evaluation.fused.as_dict()
    base = evaluation.baseline.as_dict() if evaluation.baseline else None
    lines = [f"{'':30s}{'fused':>10s}{'gyro only':>12s}"]
    for label, unit, key in rows:
        other = f" {base[key]:>11.3f}" if base else f"{'-':>12s}"
        lines.append(f"{label + ' (' + unit + ')':30s} {fused[key]:>9.3f}{other}")
    if evaluation.odometry_final is not None:
        fused_end = evaluation.odometry_final["fused"]
        base_end = evaluation.odometry_final.get("baseline")
        other = f"{base_end:>12.3f}" if base_end is not None else f"{'-':>12s}"
        lines.append(f"{'final position vs odometry (m)':30s}{fused_end:>10.3f}{other}")
    stops = evaluation.stops
    lines.append(f"stops ({evaluation.speed_source}): {stops.summary()}")
    return lines


def _cmd_follow(args: argparse.Namespace, console: Console) -> int:
    from fuzzynav.errors import FuzzynavError
    from fuzzynav.estimator import Calibration
    from fuzzynav.follow import FollowSettings, follow

    if args.rate is not None and not (args.rate > 0 and math.isfinite(args.rate)):
        raise FuzzynavError(f"--rate {args.rate:g}: must be a positive number of Hz")
    if not args.idle > 0:
        raise FuzzynavError(f"--idle {args.idle:g}: must be above 0 s")
    settings = _settings(args.config)
    calibration = Calibration.load(args.calibration) if args.calibration else None
    source = sys.stdin if args.log == "-" else Path(args.log)
    if isinstance(source, Path) and not source.is_file():
        raise FuzzynavError(f"{source}: no such file")

    def write(text: str) -> None:
        sys.stdout.write(text)
        sys.stdout.flush()

    from fuzzynav.pipeline import FIRST_ONLINE_RUN

    console.progress(f"following {args.log} ({FIRST_ONLINE_RUN})")
    rows = follow(
        source,
        write,
        settings=settings,
        calibration=calibration,
        follow_settings=FollowSettings(rate_hz=args.rate, idle_s=args.idle, closing=args.closed),
    )
    console.progress(f"{rows:,} rows written")
    return 0


def _cmd_run(args: argparse.Namespace, console: Console) -> int:
    from fuzzynav.estimator import Calibration
    from fuzzynav.outdir import check_output_directory, final_paths, output_directory
    from fuzzynav.pipeline import run, streams

    check_output_directory(args.out, args.overwrite)
    options = _read_options(args)
    in_parts = streams(args.log, options, args.mode, args.full_rate)
    console.expect(2 if in_parts else 3 + (args.mounting == "auto"))
    settings = _settings(args.config)
    calibration = Calibration.load(args.calibration) if args.calibration else None
    with output_directory(args.out, overwrite=args.overwrite, command="run") as out:
        done = run(
            args.log,
            options=options,
            settings=settings,
            calibration=calibration,
            mode=args.mode,
            full_rate=args.full_rate,
            stream_to=out,
            progress=console,
        )
        _print_run(done, console)
        files = final_paths(out, args.out, done.write(out, progress=console))
    console.result("wrote " + ", ".join(str(f) for f in files))
    return 0


def _print_run(done, console: Console) -> None:
    """What ``fuzzynav run`` prints: notes, stops, the metrics against the reference and truth."""
    log, result = done.log, done.result
    if log.metadata.description:
        console.result(f"read: {log.metadata.description}")
    if done.streamed:
        console.result(
            f"read in parts: {done.samples:,} samples; the figures draw 1 sample in "
            f"{max(1, round(done.samples / max(1, len(log.imu))))}"
        )
    for note in (*done.notes, *result.notes):
        console.result(f"note: {note}")
    stops = result.stops
    rejected = int((stops["rejected_because"] != "").sum())
    stopped = float(stops.loc[stops["rejected_because"] == "", "duration"].sum())
    console.result(
        f"{len(stops) - rejected} stops detected ({rejected} candidates rejected), "
        f"{stopped:.0f} s stopped"
    )
    if done.evaluation is not None:
        for line in _metrics_table(done.evaluation):
            console.result(line)
    if done.truth_scores is not None:
        fused, base = done.truth_scores
        console.result(
            f"against truth.csv (simulated, {done.compared}): "
            f"pitch error std {fused.pitch_std_deg:.3f} deg "
            f"(gyro only {base.pitch_std_deg:.3f}), roll error std {fused.roll_std_deg:.3f} deg "
            f"(gyro only {base.roll_std_deg:.3f}), heading error std {fused.heading_std_deg:.3f} "
            f"deg, speed error std {fused.speed_std:.3f} m/s"
        )


def _cmd_calibrate(args: argparse.Namespace, console: Console) -> int:
    from fuzzynav.pipeline import calibrate_log

    console.expect(3 + (args.mounting == "auto"))
    calibration = calibrate_log(
        args.log, _read_options(args), _settings(args.config), progress=console
    )
    calibration.save(args.out)
    q = calibration.quality
    console.result(
        f"hard iron {', '.join(f'{v:.2f}' for v in calibration.hard_iron)} µT; field "
        f"{calibration.field_magnitude:.1f} µT; heading coverage {q['heading_coverage_deg']:.0f}°; "
        f"horizontal residual {q['horizontal_residual_uT']:.2f} µT RMS"
    )
    if "eq6_points" in q:
        console.result(
            f"eq. 6: bias {calibration.heading_bias * 57.29578:+.3f} deg, scale "
            f"{calibration.heading_scale:+.5f}, from {q['eq6_points']} reference fixes, residual "
            f"{q['eq6_residual_deg']:.2f} deg"
        )
    console.result(
        f"level tilt: roll {calibration.level_roll * 57.29578:+.3f} deg, pitch "
        f"{calibration.level_pitch * 57.29578:+.3f} deg"
    )
    for note in q.get("notes", []):
        console.result(f"note: {note}")
    console.result(f"wrote {args.out}")
    return 0


def _cmd_evaluate(args: argparse.Namespace, console: Console) -> int:
    from fuzzynav.pipeline import ReadOptions, evaluate_files

    if args.out is not None:
        from fuzzynav.outdir import check_output_directory

        check_output_directory(args.out, args.overwrite)
    options = ReadOptions(fmt=args.fmt, mapping=args.mapping, can=args.can, max_gap_periods=None)
    evaluation = evaluate_files(args.estimates, args.reference, args.baseline, options)
    return _print_evaluation(args, console, evaluation)


def _print_evaluation(args: argparse.Namespace, console: Console, evaluation) -> int:
    for line in _metrics_table(evaluation):
        console.result(line)
    if args.out is not None:
        from fuzzynav.outdir import final_paths, output_directory
        from fuzzynav.pipeline import write_metrics

        with output_directory(args.out, overwrite=args.overwrite, command="evaluate") as out:
            files = final_paths(out, args.out, write_metrics(out, evaluation))
        console.result("wrote " + ", ".join(str(f) for f in files))
    return 0


def _cmd_settings(args: argparse.Namespace, console: Console) -> int:
    from fuzzynav.estimator import EstimatorSettings
    from fuzzynav.estimator.settings import settings_toml

    settings = EstimatorSettings.paper() if args.paper else EstimatorSettings()
    console.result(settings_toml(settings))
    return 0


class _UsageError(Exception):
    pass


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fuzzynav`` console script; returns the exit status."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    console = Console(args.quiet)
    handler: Callable[[argparse.Namespace, Console], int] = args.handler
    try:
        return handler(args, console)
    except _UsageError as exc:
        getattr(args, "parser", parser).error(str(exc))
    except KeyboardInterrupt:
        print("fuzzynav: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of our output went away (| head): not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:
        from fuzzynav.errors import FuzzynavError

        if args.debug:
            raise
        if isinstance(exc, FuzzynavError):
            print(f"fuzzynav: error: {exc}", file=sys.stderr)
            return EXIT_INPUT_ERROR
        if isinstance(exc, OSError):
            print(f"fuzzynav: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
            return EXIT_INPUT_ERROR
        print(
            f"fuzzynav: internal error: {type(exc).__name__}: {exc} (rerun with --debug for a "
            "traceback and report it)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL_ERROR
    return 0  # pragma: no cover - parser.error exits


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
