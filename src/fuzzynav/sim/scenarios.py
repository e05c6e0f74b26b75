"""Named scenarios: documented segment tables for the drives the project tests on.

Each scenario is deterministic (the seeds draw only sensor errors and noise); ``fuzzynav simulate
--scenario NAME --dump-scenario FILE`` writes one as TOML to start a table of one's own.
"""

from __future__ import annotations

from collections.abc import Callable

from fuzzynav.errors import ScenarioError
from fuzzynav.sim.segments import Scenario, Segment


def _stop(duration: float, engine: str = "idle") -> Segment:
    return Segment("stop", duration=duration, engine=engine)


def _go(speed: float, accel: float = 1.5) -> Segment:
    return Segment("accelerate", speed=speed, accel=accel)


def _brake(speed: float = 0.0, accel: float = 2.0) -> Segment:
    return Segment("brake", speed=speed, accel=accel)


def _cruise(duration: float) -> Segment:
    return Segment("cruise", duration=duration)


def _turn(
    direction: str, angle: float = 90.0, radius: float = 15.0, bank: float | None = None
) -> Segment:
    return Segment("turn", direction=direction, angle=angle, radius=radius, bank=bank)


def paper() -> Scenario:
    """The paper's test: a van in a parking lot, about 6 minutes, 4 stops during the drive."""
    segments = (
        _stop(30.0),  # alignment at the start, engine idling
        _go(6.0, 1.2),
        _cruise(20.0),
        _turn("right", 90, 15),
        _cruise(12.0),
        _brake(accel=1.5),
        _stop(20.0),  # stop 1
        _go(8.0, 1.5),
        _cruise(14.0),
        _turn("left", 90, 20),
        _cruise(16.0),
        _turn("left", 90, 15),
        _cruise(4.0),
        _brake(accel=1.8),
        _stop(15.0),  # stop 2
        _go(7.0, 1.3),
        _cruise(10.0),
        _turn("right", 180, 18),
        _cruise(16.0),
        _brake(accel=1.6),
        _stop(25.0),  # stop 3
        _go(6.0, 1.2),
        _turn("right", 90, 12),
        _cruise(8.0),
        _turn("left", 90, 12),
        _cruise(10.0),
        _brake(accel=1.5),
        _stop(12.0),  # stop 4
        _go(5.0, 1.0),
        _cruise(8.0),
        _turn("right", 90, 10),
        _cruise(5.0),
        _brake(accel=1.2),
        _stop(20.0, engine="off"),  # parked at the end
    )
    return Scenario(
        name="paper",
        description=(
            "A van in a parking lot at the University of Calgary, as in Wang & Gao's field test: "
            "30 s alignment, then about 5 minutes of driving at 5-8 m/s with right and left turns "
            "(radius 10-20 m) and 4 stops of 12-25 s, parked with the engine off at the end."
        ),
        segments=segments,
        initial_heading_deg=30.0,
        disturbances_per_hour=6.0,
    )


def urban() -> Scenario:
    """15 minutes of stop-and-go: traffic-light stops of 5-60 s and right-angle turns."""
    stops = (35, 5, 60, 12, 45, 8, 25, 50, 15)
    turns = ("right", None, "left", "right", None, "left", "left", None, "right")
    cruise = (35, 45, 30, 40, 42, 32, 35, 45, 32)
    segments: list[Segment] = [_stop(20.0)]
    for stop, turn, cruise_s in zip(stops, turns, cruise, strict=True):
        segments += [_go(13.9, 1.8), _cruise(cruise_s)]
        if turn is not None:
            segments += [_brake(5.0, 2.0), _turn(turn, 90, 11), _go(11.0, 1.5), _cruise(8.0)]
        segments += [_brake(accel=2.2), _stop(float(stop))]
    return Scenario(
        name="urban",
        description=(
            "15 minutes of city driving: up to 50 km/h between traffic lights, 9 stops of 5-60 s, "
            "6 right-angle turns (radius 11 m at 5 m/s), ordinary road roughness."
        ),
        segments=tuple(segments),
        place=paper().place,
        initial_heading_deg=0.0,
        disturbances_per_hour=20.0,
    )


def highway() -> Scenario:
    """10 minutes of smooth cruising with lane changes and no stop after the start."""
    segments: list[Segment] = [
        _stop(20.0),
        _go(15.0, 2.0),
        Segment("turn", direction="right", angle=40, radius=120),
        _go(30.0, 1.5),
        Segment("cruise", duration=30.0, roughness=0.6),
    ]
    pattern = (
        Segment("lane_change", direction="left", width=3.5, duration=6.0),
        _cruise(35.0),
        Segment("turn", direction="right", angle=12, radius=1200),
        _cruise(30.0),
        Segment("lane_change", direction="right", width=3.5, duration=5.0),
        _cruise(40.0),
        Segment("accelerate", speed=33.0, accel=0.5),
        _cruise(25.0),
        Segment("turn", direction="left", angle=15, radius=1500),
        _cruise(30.0),
        Segment("brake", speed=28.0, accel=0.6),
        _cruise(30.0),
        Segment("lane_change", direction="left", width=3.5, duration=6.0),
        _cruise(20.0),
        Segment("accelerate", speed=30.0, accel=0.4),
    )
    segments += list(pattern) + list(pattern[:9]) + [_cruise(45.0)]
    return Scenario(
        name="highway",
        description=(
            "10 minutes on a smooth motorway (roughness 0.6) at 28-33 m/s: on-ramp from a stop, "
            "then lane changes and gentle curves (radius 1.2-1.5 km), no stop after the start; "
            "the hard case for a jerk-based stop detector."
        ),
        segments=tuple(segments),
        initial_heading_deg=90.0,
        disturbances_per_hour=12.0,
    )


def hilly() -> Scenario:
    """Grades up to 10 %, stops on slopes and banked curves."""
    g = Segment
    segments = (
        _stop(20.0),
        _go(10.0),
        g("grade", grade=6.0, distance=60.0),
        _cruise(15.0),
        g("grade", grade=10.0, distance=50.0),
        _cruise(8.0),
        _brake(accel=1.5),
        _stop(20.0),  # stopped on a 10 % climb
        _go(9.0, 1.2),
        g("grade", grade=2.0, distance=60.0),
        _turn("right", 90, 40, bank=5.0),
        g("bank", bank=3.0, duration=4.0),
        _cruise(10.0),
        g("bank", bank=0.0, duration=4.0),
        g("grade", grade=-8.0, distance=70.0),
        _cruise(12.0),
        _brake(accel=1.5),
        _stop(15.0),  # stopped on an 8 % descent
        _go(11.0),
        _turn("left", 120, 45, bank=6.0),
        g("grade", grade=-3.0, distance=50.0),
        _cruise(10.0),
        g("grade", grade=7.0, distance=80.0),
        _turn("right", 60, 50, bank=4.0),
        _cruise(10.0),
        _brake(accel=1.8),
        _stop(18.0),  # stopped on a 7 % climb
        _go(10.0),
        g("grade", grade=0.0, distance=60.0),
        _turn("left", 90, 35, bank=5.0),
        g("grade", grade=-10.0, distance=60.0),
        _cruise(8.0),
        g("grade", grade=0.0, distance=60.0),
        _cruise(10.0),
        _brake(accel=1.5),
        _stop(15.0, engine="off"),
    )
    return Scenario(
        name="hilly",
        description=(
            "About 6 minutes on hill roads: grades from -10 % to +10 %, three stops on slopes "
            "(+10 %, -8 %, +7 %), banked curves (4-6 deg) and a banked straight (3 deg)."
        ),
        segments=segments,
        initial_heading_deg=200.0,
        roughness=1.2,
    )


def calibration() -> Scenario:
    """Two full circles each way and a figure-eight with stops (magnetometer, mounting)."""
    segments = (
        _stop(20.0),
        _go(4.0, 1.0),
        _turn("right", 720, 12),
        _brake(accel=1.0),
        _stop(10.0),
        _go(4.0, 1.0),
        _turn("left", 720, 12),
        _brake(accel=1.0),
        _stop(10.0),
        _go(4.0, 1.0),
        _turn("right", 360, 10),
        _turn("left", 360, 10),
        _brake(accel=1.0),
        _stop(10.0),
        _go(4.0, 1.0),
        _turn("right", 360, 10),
        _turn("left", 360, 10),
        _brake(accel=1.0),
        _stop(15.0, engine="off"),
    )
    return Scenario(
        name="calibration",
        description=(
            "The once-per-installation calibration drive in an empty parking lot at 4 m/s: two "
            "full circles to the right, two to the left (radius 12 m), then a figure-eight twice "
            "(radius 10 m), with stops between; heading diversity for hard/soft-iron and "
            "mounting fits."
        ),
        segments=segments,
        disturbances_per_hour=0.0,
    )


def static() -> Scenario:
    """Two hours parked with the engine off: no motion, no vibration (sensor error studies)."""
    return Scenario(
        name="static",
        description="Two hours parked with the engine off: the sensors' own errors alone.",
        segments=(_stop(7200.0, engine="off"),),
        disturbances_per_hour=0.0,
    )


def _circle(direction: str, angle: float, radius: float, ramp: float = 2.0) -> Segment:
    """A constant-rate turn: the yaw rate builds up over ``ramp`` s, then holds."""
    return Segment("turn", direction=direction, angle=angle, radius=radius, ramp=ramp)


def cruise() -> Scenario:
    """9 minutes of smooth driving that begins on the move and never stops."""
    g = Segment
    segments = (
        _cruise(30.0),
        _go(14.0, 0.6),
        _turn("left", 35, 350),  # a long bend at 2.3 deg/s: a rate to mistake for drift
        _cruise(40.0),
        _brake(5.0, 0.8),
        _cruise(15.0),  # rolling slowly in traffic: quiet, not stopped
        _go(12.0, 0.8),
        g("lane_change", direction="right", width=3.5, duration=6.0),
        _cruise(40.0),
        _turn("right", 90, 60),
        _cruise(30.0),
        _go(16.0, 0.5),
        _turn("left", 20, 800),
        _cruise(60.0),
        _brake(4.0, 0.5),
        _cruise(10.0),
        _go(11.0, 0.7),
        _turn("right", 120, 250),
        _cruise(45.0),
        _brake(8.0, 0.6),
        _cruise(30.0),
    )
    return Scenario(
        name="cruise",
        description=(
            "9 minutes of smooth driving (roughness 0.8) that starts at 10 m/s and never stops: "
            "4-16 m/s, slow rolling at 4-5 m/s in traffic, long bends at 2-3 deg/s, a lane change; "
            "the hard case for a stop detector on a quiet car."
        ),
        segments=segments,
        initial_heading_deg=60.0,
        initial_speed=10.0,
        roughness=0.8,
        disturbances_per_hour=12.0,
    )


def roundabout() -> Scenario:
    """Two minutes of circling at 20 deg/s with a stop inside the roundabout."""
    segments = (
        _stop(15.0),
        _go(8.0, 1.5),
        _cruise(10.0),
        _brake(4.5, 1.5),
        _turn("right", 30, 20),  # entry
        _circle("left", 1260, 13.0),  # 3.5 laps at 19.8 deg/s
        _brake(accel=1.5),
        _stop(10.0),  # yielding inside the roundabout
        _go(4.5, 1.0),
        _circle("left", 900, 13.0),  # 2.5 laps
        _turn("right", 30, 20),  # exit
        _go(10.0, 1.5),
        _cruise(15.0),
        _brake(accel=1.8),
        _stop(12.0),
    )
    return Scenario(
        name="roundabout",
        description=(
            "A roundabout of radius 13 m: 3.5 laps at 4.5 m/s (19.8 deg/s), a 10-s stop inside, "
            "2.5 more laps, out and a stop; about 2 minutes of sustained turning."
        ),
        segments=segments,
        initial_heading_deg=330.0,
        disturbances_per_hour=12.0,
    )


def creep() -> Scenario:
    """6 minutes of queueing traffic at 0.5-3 m/s, with stops of 2-30 s."""
    stops = (3.0, 8.0, 2.0, 20.0, 4.0, 30.0, 6.0, 3.0)
    turns = (None, "right", None, None, "left", None, None, "right")
    segments: list[Segment] = [_stop(15.0)]
    for stop, turn in zip(stops, turns, strict=True):
        segments += [
            Segment("accelerate", speed=2.5, accel=0.8),
            _cruise(6.0),
            Segment("brake", speed=0.5, accel=0.6),
            _cruise(8.0),  # crawling at 0.5 m/s: almost a stop
            Segment("accelerate", speed=3.0, accel=0.7),
        ]
        if turn is not None:
            segments.append(_turn(turn, 90, 8))
        segments += [_cruise(5.0), _brake(accel=1.0), _stop(stop)]
    return Scenario(
        name="creep",
        description=(
            "6 minutes of stop-and-go in a queue: 0.5-3 m/s, crawls of 8 s at 0.5 m/s, "
            "right-angle turns at 3 m/s, 8 stops of 2-30 s."
        ),
        segments=tuple(segments),
        initial_heading_deg=120.0,
        disturbances_per_hour=30.0,
    )


def robot() -> Scenario:
    """A skid-steer ground robot's run: 0.5-1.5 m/s, spins in place, stops of 3-20 s."""
    spin = Segment
    segments = (
        _stop(20.0),
        _go(1.0, 0.5),
        _cruise(20.0),
        _brake(accel=0.8),
        _stop(3.0),
        spin("spin", direction="right", angle=90),
        _go(1.2, 0.5),
        _cruise(15.0),
        _turn("left", 90, 2.0),
        _cruise(10.0),
        _brake(accel=0.8),
        spin("spin", direction="left", angle=180, duration=6.0),
        _go(1.5, 0.6),
        _cruise(30.0),
        _brake(0.5, 0.5),
        _turn("right", 180, 1.5),
        _go(1.0, 0.5),
        _cruise(20.0),
        _brake(accel=0.8),
        _stop(10.0),
        spin("spin", direction="right", angle=360, duration=10.0),
        _go(0.8, 0.4),
        _cruise(15.0),
        _brake(accel=0.8),
        _stop(15.0),
    )
    return Scenario(
        name="robot",
        description=(
            "A skid-steer ground robot (vehicle robot): 0.5-1.5 m/s, three spins in "
            "place (90, 180 and 360 deg), tight turns of 1.5-2 m radius, stops of 3-20 s."
        ),
        segments=segments,
        initial_heading_deg=45.0,
        disturbances_per_hour=0.0,
        vehicle="robot",
    )


def garage() -> Scenario:
    """A parking garage: three turns of a helical ramp up at 8 %, a stop, and back down."""
    g = Segment
    segments = (
        _stop(15.0),
        _go(5.0, 1.2),
        _cruise(8.0),
        _brake(3.5, 1.0),
        g("grade", grade=8.0, distance=10.0),
        g("turn", direction="left", angle=1080, radius=10.0, ramp=2.0, bank=3.0),
        g("grade", grade=0.0, distance=8.0),
        _cruise(5.0),
        _brake(accel=1.2),
        _stop(12.0),  # the top deck
        _go(3.5, 1.0),
        _turn("right", 90, 8),
        g("grade", grade=-8.0, distance=10.0),
        g("turn", direction="right", angle=1080, radius=10.0, ramp=2.0, bank=3.0),
        g("grade", grade=0.0, distance=8.0),
        _cruise(5.0),
        _brake(accel=1.2),
        _stop(10.0),
    )
    return Scenario(
        name="garage",
        description=(
            "A parking garage: three turns of a helical ramp (radius 10 m, 8 %, banked 3 deg) up "
            "at 3.5 m/s and 20 deg/s, a stop on the top deck, three turns back down."
        ),
        segments=segments,
        initial_heading_deg=0.0,
        disturbances_per_hour=60.0,
    )


def mountain() -> Scenario:
    """9 minutes of mountain road that begins on the move and never stops."""
    g = Segment
    segments = (
        _cruise(20.0),
        g("grade", grade=8.0, distance=120.0),
        _cruise(60.0),  # a minute up an 8 % climb: a tilt that stays is not drift
        _turn("left", 120, 60, bank=4.0),
        _cruise(40.0),
        g("grade", grade=10.0, distance=80.0),
        _cruise(30.0),
        _turn("right", 150, 50, bank=5.0),
        _cruise(30.0),
        g("grade", grade=0.0, distance=100.0),  # the pass
        _cruise(40.0),
        g("grade", grade=-9.0, distance=120.0),
        _cruise(70.0),  # the long descent
        _turn("left", 90, 40, bank=4.0),
        _cruise(30.0),
        _brake(6.0, 1.0),
        _cruise(20.0),
        _go(14.0, 0.8),
        g("grade", grade=-4.0, distance=100.0),
        _cruise(40.0),
        g("grade", grade=0.0, distance=100.0),
        _cruise(40.0),
    )
    return Scenario(
        name="mountain",
        description=(
            "9 minutes of mountain road that starts at 12 m/s and never stops: minutes on "
            "grades of +8 %, +10 % and -9 %, banked hairpins (4-5 deg), 6-14 m/s; the hard case "
            "for levelling a tilt where no stop measures the gyro drift."
        ),
        segments=segments,
        initial_heading_deg=30.0,
        initial_speed=12.0,
        roughness=0.8,
        disturbances_per_hour=12.0,
    )


SCENARIOS: dict[str, Callable[[], Scenario]] = {
    "paper": paper,
    "urban": urban,
    "highway": highway,
    "hilly": hilly,
    "calibration": calibration,
    "static": static,
    "cruise": cruise,
    "roundabout": roundabout,
    "creep": creep,
    "robot": robot,
    "garage": garage,
    "mountain": mountain,
}


def named_scenario(name: str) -> Scenario:
    """The named scenario ``name`` (one of :data:`SCENARIOS`)."""
    try:
        return SCENARIOS[name]()
    except KeyError:
        raise ScenarioError(
            f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)} "
            "or pass a segment table"
        ) from None
