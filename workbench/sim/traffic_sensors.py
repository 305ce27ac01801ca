"""Target sensors: AIS (Class A and B, real AIVDM messages) and radar (IMO MSC.192(79)).

The engine calls :meth:`AISSensor.reports` and :meth:`RadarSensor.reports` at
every tick with the true own state and the true targets
(:class:`TargetTruth`); each sensor returns the
:class:`observers.tracker.TargetReport` objects delivered at that tick (it keeps
its own latency queue) and draws its noise only from its own generator.

AIS
---
Each target with a transponder (``ais_class`` ``"A"`` or ``"B"``) transmits a
position report at the ITU-R M.1371-5 (Annex 1, Tables 1 and 2) interval of its
present speed and rate of turn:

- Class A (message 1, status "under way"): 0-14 kn 10 s, and changing course
  3 1/3 s; 14-23 kn 6 s, and changing course 2 s; over 23 kn 2 s. "Changing
  course" is taken as ``|ROT| >= course_change_rate_deg_s`` (default 1/6 deg/s:
  5 deg in 30 s; an assumption, the recommendation names no rate). The
  anchored/moored intervals (3 min) need a navigational status, which targets
  do not carry, and are not modelled.
- Class B "SO" (message 18): up to 2 kn 3 min, 2-14 kn 30 s, 14-23 kn 15 s,
  over 23 kn 5 s.
- Static data every 6 min (message 5 for Class A, message 24 parts A and B for
  Class B), the first with the first position report; the dimensions (A + B =
  length, C + D = beam, whole metres, reference point midship on the centre
  line) reach the tracker from the decoded message.

The first report of a target comes at a uniformly random phase inside its first
interval (slots are not synchronised between ships). Each report's position is
the truth plus white noise (``position_noise_m`` per axis), converted to
latitude/longitude about a local flat-earth origin, ENCODED with ``pyais`` as the
real AIVDM message (message resolution: 1/10000 min of arc, SOG 1/10 kn, COG
1/10 deg, heading 1 deg, ROT as ``4.733 sqrt(|ROT| deg/min)``) and DECODED back;
the report is built from the decoded fields only. A message is lost with
probability ``loss_probability`` and delivered ``latency_s`` later.

Radar
-----
Every ``scan_period_s`` the radar measures range and true bearing of each target
within ``max_range_m`` detected with probability ``detection_probability``; all
targets of a scan are sampled at the scan tick. Noise is normal with standard
deviation ``range_sigma_m`` (default ``max(50 m, 1 % of range) / 1.96``) and
``bearing_sigma_deg`` (default ``2 / 1.96`` deg): IMO MSC.192(79) 5.25.4.7.1,
"measured target range and bearing within 50 m (or 1 % of target range) and
2 deg", read as 95 % figures.

Scenario keys (``[sensors.ais]`` and ``[sensors.radar]``; angles in degrees) and the
constructor keywords they set:

=========================  ======================================================
ais key (keyword)          default (source)
=========================  ======================================================
position_noise             2.0 m per axis, white (GPS SPS Performance Standard
(position_noise_m)         2020, 4.9 m 95 % horizontal; the own-ship GNSS figure of
                           :mod:`workbench.sim.sensors`)
sog_noise (sog_noise_kn)   0.0 kn (the transponder's GNSS SOG taken as exact to the
                           0.1 kn resolution; an assumption)
cog_noise (cog_noise_deg)  0.0 deg (the same for COG and its 0.1 deg resolution)
loss_probability           0.0 (no loss; the standard gives no rate: set it for a
                           loaded VHF data link)
latency (latency_s)        0.0 s (a slot lasts 26.7 ms, ITU-R M.1371)
origin_lat                 0.0 deg, latitude of the local origin (x = y = 0); the
(origin_lat_deg)           HILS ``--origin`` for consistent positions
origin_lon                 0.0 deg
(origin_lon_deg)
course_change_rate         1/6 deg/s (above)
(course_change_rate_deg_s)
=========================  ======================================================

=========================  ======================================================
radar key (keyword)        default (source)
=========================  ======================================================
range_sigma                none: max(50 m, 1 % of range) / 1.96 (MSC.192(79)), m
(range_sigma_m)
bearing_sigma              none: 2 / 1.96 deg (MSC.192(79)), deg
(bearing_sigma_deg)
scan_period                3.0 s (20 rpm antenna; an assumption, the standard
(scan_period_s)            fixes no rotation rate)
max_range (max_range_m)    22224 m = 12 NM (MSC.192(79) 5.25.1.3: tracking range
                           at least 12 NM)
detection_probability      0.9 (MSC.192(79) 5.3: detection figures are stated for
                           a probability of detection of 90 %)
latency (latency_s)        0.0 s
=========================  ======================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from observers.tracker import TargetReport, radar_sigmas
from plants.core import check_number
from plants.errors import InputError
from workbench.sim.sensors import period_ticks

__all__ = ["TargetTruth", "AISSensor", "RadarSensor", "build_target_sensors", "AIS_DEFAULTS",
           "RADAR_DEFAULTS", "ais_interval", "to_latlon", "from_latlon", "local_radii", "WGS84_A",
           "WGS84_E2"]

KNOT = 1852.0 / 3600.0
"""One knot, m/s."""

WGS84_A = 6378137.0
"""WGS 84 semi-major axis, m."""

WGS84_E2 = 6.69437999014e-3
"""WGS 84 first eccentricity squared."""

STATIC_INTERVAL_S = 360.0
"""Static and voyage data interval, s (ITU-R M.1371: every 6 min)."""


@dataclass(frozen=True)
class TargetTruth:
    """True state of one target at a tick (the engine forms it).

    Attributes
    ----------
    name : str
    mmsi : int
    x, y, psi, u, v, r : float
        Position north/east (m), heading (rad), body velocities (m/s) and yaw rate (rad/s).
    sog, cog, rot : float
        Speed (m/s) and course (rad) over ground, rate of turn (rad/s).
    length, beam : float
        m.
    ais_class : str or None
        ``"A"``, ``"B"`` or None (no AIS transponder).
    """

    name: str
    mmsi: int
    x: float
    y: float
    psi: float
    u: float
    v: float
    r: float
    sog: float
    cog: float
    rot: float
    length: float
    beam: float
    ais_class: str | None


def local_radii(lat0_deg: float) -> tuple[float, float]:
    """Meridian and prime-vertical radii of curvature of the WGS 84 ellipsoid at ``lat0``, m.

    ``a (1 - e^2) / (1 - e^2 sin^2 lat0)^1.5`` and ``a / sqrt(1 - e^2 sin^2 lat0)``
    (the same local flat-earth frame as the own ship's GGA in :mod:`workbench.io.hils`).
    """
    s2 = math.sin(math.radians(lat0_deg)) ** 2
    return (WGS84_A * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s2) ** 1.5,
            WGS84_A / math.sqrt(1.0 - WGS84_E2 * s2))


def to_latlon(x: float, y: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """Latitude and longitude (deg) of a local north/east position (flat earth about an origin).

    ``lat = lat0 + x / R_N``, ``lon = lon0 + y / (R_E cos lat0)`` with the WGS 84
    radii at the origin (:func:`local_radii`); exact inverse of :func:`from_latlon`.
    """
    rn, re = local_radii(lat0_deg)
    lat = lat0_deg + math.degrees(x / rn)
    lon = lon0_deg + math.degrees(y / (re * math.cos(math.radians(lat0_deg))))
    return lat, lon


def from_latlon(lat: float, lon: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """Local north/east position (m) of a latitude and longitude (inverse of :func:`to_latlon`)."""
    rn, re = local_radii(lat0_deg)
    x = math.radians(lat - lat0_deg) * rn
    y = math.radians(lon - lon0_deg) * re * math.cos(math.radians(lat0_deg))
    return x, y


def ais_interval(ais_class: str, sog: float, rot: float,
                 course_change_rate: float = math.radians(1.0 / 6.0)) -> float:
    """Reporting interval of a moving ship's position report, s (ITU-R M.1371-5).

    Parameters
    ----------
    ais_class : str
        ``"A"`` or ``"B"``.
    sog : float
        Speed over ground, m/s.
    rot : float
        Rate of turn, rad/s.
    course_change_rate : float
        |ROT| at and above which a Class A ship counts as changing course, rad/s.

    Examples
    --------
    >>> ais_interval("A", 10 * KNOT, 0.0), ais_interval("A", 10 * KNOT, 0.01)
    (10.0, 3.3333333333333335)
    >>> ais_interval("B", 1 * KNOT, 0.0), ais_interval("B", 20 * KNOT, 0.0)
    (180.0, 15.0)
    """
    kn = sog / KNOT
    if ais_class == "A":
        turning = abs(rot) >= course_change_rate
        if kn > 23.0:
            return 2.0
        if kn > 14.0:
            return 2.0 if turning else 6.0
        return 10.0 / 3.0 if turning else 10.0
    if ais_class == "B":
        if kn <= 2.0:
            return 180.0
        if kn <= 14.0:
            return 30.0
        if kn <= 23.0:
            return 15.0
        return 5.0
    raise InputError(f"ais_class = {ais_class!r}: expected 'A' or 'B'")


#: defaults of ``[sensors.ais]`` by scenario key (module docstring)
AIS_DEFAULTS: dict[str, float] = {
    "position_noise": 2.0, "sog_noise": 0.0, "cog_noise": 0.0, "loss_probability": 0.0,
    "latency": 0.0, "origin_lat": 0.0, "origin_lon": 0.0, "course_change_rate": 1.0 / 6.0,
}

#: defaults of ``[sensors.radar]`` by scenario key (module docstring; None = MSC.192(79))
RADAR_DEFAULTS: dict[str, float | None] = {
    "range_sigma": None, "bearing_sigma": None, "scan_period": 3.0,
    "max_range": 12.0 * 1852.0, "detection_probability": 0.9, "latency": 0.0,
}

#: scenario key -> constructor keyword (the keywords carry their unit)
_KEYWORDS: dict[str, dict[str, str]] = {
    "ais": {"position_noise": "position_noise_m", "sog_noise": "sog_noise_kn",
            "cog_noise": "cog_noise_deg", "loss_probability": "loss_probability",
            "latency": "latency_s", "origin_lat": "origin_lat_deg", "origin_lon": "origin_lon_deg",
            "course_change_rate": "course_change_rate_deg_s"},
    "radar": {"range_sigma": "range_sigma_m", "bearing_sigma": "bearing_sigma_deg",
              "scan_period": "scan_period_s", "max_range": "max_range_m",
              "detection_probability": "detection_probability", "latency": "latency_s"},
}


def _brief(v: Any, n: int = 160) -> str:
    """``repr(v)``, cut to ``n`` characters (a flood of text stays a short message)."""
    text = repr(list(v) if isinstance(v, tuple) else v)
    return text if len(text) <= n else text[: n - 5] + " ...]"


def _nonneg(name: str, v: Any) -> float:
    check_number(v, name)  # a bool, a string or an array is refused, never converted
    f = float(v)
    if not (math.isfinite(f) and f >= 0.0):
        raise InputError(f"{name} = {v!r}: expected a finite number >= 0")
    return f


def _probability(name: str, v: Any) -> float:
    check_number(v, name)
    f = float(v)
    if not (0.0 <= f <= 1.0):
        raise InputError(f"{name} = {v!r}: expected a probability in [0, 1]")
    return f


class _Queue:
    """Reports waiting for their delivery tick."""

    def __init__(self) -> None:
        self.items: list[tuple[int, int, TargetReport]] = []
        self.n = 0

    def push(self, k: int, rep: TargetReport) -> None:
        self.items.append((k, self.n, rep))
        self.n += 1

    def pop(self, k: int) -> list[TargetReport]:
        out = [r for kk, _, r in sorted(self.items, key=lambda e: (e[0], e[1])) if kk <= k]
        self.items = [e for e in self.items if e[0] > k]
        return out


class AISSensor:
    """AIS receiver on the own ship: Class A / B position and static reports as AIVDM.

    Parameters
    ----------
    tick : float
        Base tick, s.
    rng : numpy.random.Generator
        The sensor's own generator.
    position_noise_m : float
        Std of the reported position per axis, m.
    sog_noise_kn, cog_noise_deg : float
        Std of the reported SOG (kn) and COG (deg) before quantisation.
    loss_probability : float
        Probability that a message is not received.
    latency_s : float
        Delay from transmission to delivery, s (rounded to ticks).
    origin_lat_deg, origin_lon_deg : float
        Latitude and longitude of the local origin, deg.
    course_change_rate_deg_s : float
        |ROT| from which a Class A ship reports as changing course, deg/s.

    Attributes
    ----------
    sent, lost : int
        Messages transmitted and lost (position and static).
    """

    channel = "ais"

    def __init__(self, tick: float, rng: np.random.Generator, *, position_noise_m: float = 2.0,
                 sog_noise_kn: float = 0.0, cog_noise_deg: float = 0.0,
                 loss_probability: float = 0.0, latency_s: float = 0.0,
                 origin_lat_deg: float = 0.0, origin_lon_deg: float = 0.0,
                 course_change_rate_deg_s: float = 1.0 / 6.0) -> None:
        self.tick = float(tick)
        self.rng = rng
        self.sp = _nonneg("sensors.ais.position_noise_m", position_noise_m)
        self.ss = _nonneg("sensors.ais.sog_noise_kn", sog_noise_kn)
        self.sc = _nonneg("sensors.ais.cog_noise_deg", cog_noise_deg)
        self.loss = _probability("sensors.ais.loss_probability", loss_probability)
        self.latency = round(_nonneg("sensors.ais.latency_s", latency_s) / self.tick)
        check_number(origin_lat_deg, "sensors.ais.origin_lat_deg", "deg")
        lat0 = float(origin_lat_deg)
        if not (-80.0 <= lat0 <= 80.0):
            raise InputError(f"sensors.ais.origin_lat_deg = {origin_lat_deg!r}: expected a "
                             "latitude in [-80, 80] deg (flat earth about the origin)")
        check_number(origin_lon_deg, "sensors.ais.origin_lon_deg", "deg")
        lon0 = float(origin_lon_deg)
        if not (-180.0 <= lon0 <= 180.0):
            raise InputError(f"sensors.ais.origin_lon_deg = {origin_lon_deg!r}: expected "
                             "[-180, 180] deg")
        self.lat0, self.lon0 = lat0, lon0
        self.cc = math.radians(_nonneg("sensors.ais.course_change_rate_deg_s",
                                       course_change_rate_deg_s))
        self.reset()

    def reset(self) -> None:
        """Forget the schedules, the queue and the counts."""
        self._due: dict[int, float] = {}
        self._static_due: dict[int, float] = {}
        self._queue = _Queue()
        self.sent = 0
        self.lost = 0
        self._seq = 0

    def _received(self) -> bool:
        self.sent += 1
        if self.loss > 0.0 and self.rng.random() < self.loss:
            self.lost += 1
            return False
        return True

    def position_sentences(self, tg: TargetTruth) -> list[str]:
        """The AIVDM sentences of a position report of ``tg`` (noise drawn from the generator)."""
        from pyais.encode import encode_dict

        ex, ey = self.rng.standard_normal(2) * self.sp if self.sp > 0 else (0.0, 0.0)
        lat, lon = to_latlon(tg.x + ex, tg.y + ey, self.lat0, self.lon0)
        sog_kn = max(0.0, tg.sog / KNOT + (self.rng.standard_normal() * self.ss if self.ss else 0))
        cog_deg = (math.degrees(tg.cog) + (self.rng.standard_normal() * self.sc if self.sc
                                           else 0.0)) % 360.0
        n_sog = min(1022, round(sog_kn * 10.0))  # 102.2 kn and more: 1022
        n_cog = round(cog_deg * 10.0) % 3600
        hdg = round(math.degrees(tg.psi)) % 360
        fields: dict[str, Any] = {
            "mmsi": int(tg.mmsi), "lat": lat, "lon": lon,
            # the encoder truncates: a quarter step above the integer keeps it exact
            "speed": (n_sog + 0.25) / 10.0, "course": (n_cog + 0.25) / 10.0, "heading": hdg,
            "accuracy": 1 if 1.96 * self.sp <= 10.0 else 0,
        }
        if tg.ais_class == "A":
            rot = math.degrees(tg.rot) * 60.0  # deg/min
            rot = math.copysign(min(abs(rot), 708.0), rot)
            if abs(rot) in (127.0, 128.0):  # pyais reads these as the raw codes
                rot = math.copysign(abs(rot) + 1e-6, rot)
            fields.update({"type": 1, "status": 0, "turn": rot})
            channel = "A"
        else:
            fields.update({"type": 18, "cs": 1})
            channel = "B"
        return list(encode_dict(fields, talker_id="AI", sentence_type="VDM",
                                radio_channel=channel))

    def static_sentences(self, tg: TargetTruth) -> list[str]:
        """The AIVDM sentences of the static data of ``tg`` (message 5, or 24 A and B)."""
        from pyais.encode import encode_dict

        L, B = round(tg.length), round(tg.beam)
        bow = min(511, L // 2)
        port = min(63, B // 2)
        dims = {"to_bow": bow, "to_stern": min(511, L - bow), "to_port": port,
                "to_starboard": min(63, B - port)}
        name = tg.name.upper()[:20]
        self._seq = (self._seq + 1) % 10
        if tg.ais_class == "A":
            return list(encode_dict({"type": 5, "mmsi": int(tg.mmsi), "shipname": name,
                                     "ship_type": 70, "ais_version": 2, **dims},
                                    talker_id="AI", sentence_type="VDM", radio_channel="A",
                                    seq_id=self._seq))
        a = encode_dict({"type": 24, "partno": 0, "mmsi": int(tg.mmsi), "shipname": name},
                        talker_id="AI", sentence_type="VDM", radio_channel="B")
        b = encode_dict({"type": 24, "partno": 1, "mmsi": int(tg.mmsi), "ship_type": 37,
                         **dims}, talker_id="AI", sentence_type="VDM", radio_channel="B")
        return [*a, *b]

    def decode(self, sentences: Sequence[str], t: float) -> TargetReport:
        """The report built from the decoded fields of AIVDM ``sentences`` sampled at ``t`` s.

        Position reports (1, 2, 3, 18) give position, SOG, COG, heading and ROT
        (fields "not available" become None, a position "not available" too); static
        reports (5, 24) give length and beam.

        Raises
        ------
        InputError
            Not a sequence of sentences, a wrong checksum, a malformed or incomplete
            message, or a message type other than 1, 2, 3, 5, 18 and 24 (naming the
            sentences).
        """
        from pyais import decode as ais_decode
        from pyais.exceptions import AISBaseException
        from pyais.messages import TurnRate

        if isinstance(sentences, str | bytes) or not isinstance(sentences, Sequence) or not (
                sentences and all(isinstance(x, str | bytes) for x in sentences)):
            raise InputError(f"AIVDM sentences = {_brief(sentences)}: expected a non-empty list "
                             "of the sentences (str) of one message")
        try:
            m = ais_decode(*sentences, error_if_checksum_invalid=True)
            mt = int(m.msg_type)
            if mt in (1, 2, 3, 18):
                return self._position_report(m, mt, sentences, t, TurnRate)
            if mt not in (5, 24):
                raise InputError(f"message type {mt}: expected 1, 2, 3, 18 (position) or 5, 24 "
                                 "(static data)")
            if mt == 24 and int(m.partno) == 0:  # part A: the name only
                return TargetReport("ais", float(t), int(m.mmsi), sentences=tuple(sentences))
            length = float(m.to_bow + m.to_stern) or None
            beam = float(m.to_port + m.to_starboard) or None
        except InputError as exc:
            raise InputError(f"AIVDM {_brief(sentences)}: {exc}") from None
        except (AISBaseException, AttributeError, TypeError, ValueError) as exc:
            why = _brief(str(exc), 120)
            raise InputError(f"AIVDM {_brief(sentences)}: {type(exc).__name__}: {why}; "
                             "expected a complete AIS message with valid checksums") from None
        return TargetReport("ais", float(t), int(m.mmsi), length=length, beam=beam,
                            sentences=tuple(sentences))

    def _position_report(self, m: Any, mt: int, sentences: Sequence[str], t: float,
                         turn_rate: Any) -> TargetReport:
        """The report of a decoded position message (1, 2, 3, 18)."""
        if not (-90.0 <= float(m.lat) <= 90.0 and -180.0 <= float(m.lon) <= 180.0):
            x = y = None  # 91 / 181 deg: position not available
        else:
            x, y = from_latlon(float(m.lat), float(m.lon), self.lat0, self.lon0)
        sog = None if float(m.speed) >= 102.3 else float(m.speed) * KNOT
        cog = None if float(m.course) >= 360.0 else math.radians(float(m.course))
        hdg = None if int(m.heading) >= 360 else math.radians(float(m.heading))
        rot = None
        if mt != 18:
            turn = m.turn
            if not isinstance(turn, turn_rate):
                rot = math.radians(float(turn)) / 60.0
        return TargetReport("ais", float(t), int(m.mmsi), x=x, y=y, sog=sog, cog=cog,
                            heading=hdg, rot=rot, sentences=tuple(sentences))

    def reports(self, k: int, t: float, own: Mapping[str, float],
                targets: Sequence[TargetTruth]) -> list[TargetReport]:
        """The AIS reports delivered at tick ``k`` (time ``t`` s); targets without AIS are silent.

        Parameters
        ----------
        k : int
            Tick index.
        t : float
            Time of the tick, s.
        own : mapping
            True own state (unused by AIS: the messages carry absolute positions).
        targets : sequence of TargetTruth
        """
        eps = 1e-9
        for tg in targets:
            if tg.ais_class is None:
                continue
            key = int(tg.mmsi)
            interval = ais_interval(tg.ais_class, tg.sog, tg.rot, self.cc)
            if key not in self._due:
                self._due[key] = t + float(self.rng.uniform(0.0, interval))
                self._static_due[key] = self._due[key]
            if t + eps >= self._due[key]:
                if self._received():
                    self._queue.push(k + self.latency, self.decode(self.position_sentences(tg),
                                                                   t))
                self._due[key] = max(self._due[key] + interval, t + self.tick * 0.5)
            if t + eps >= self._static_due[key]:
                sent = self.static_sentences(tg)
                # message 5 (two sentences) is one message; 24 A and 24 B are two
                parts = [sent] if tg.ais_class == "A" else [[x] for x in sent]
                for part in parts:
                    if self._received():
                        self._queue.push(k + self.latency, self.decode(part, t))
                self._static_due[key] += STATIC_INTERVAL_S
        return self._queue.pop(k)


class RadarSensor:
    """Navigation radar plot extractor: range and true bearing per scan (module docstring).

    Parameters
    ----------
    tick : float
        Base tick, s.
    rng : numpy.random.Generator
        The sensor's own generator.
    range_sigma_m, bearing_sigma_deg : float or None
        Noise standard deviations; None: the MSC.192(79) figures (:func:`radar_sigmas`).
    scan_period_s : float
        Antenna rotation period, s (a whole number of ticks).
    max_range_m : float
        Targets beyond it are not seen, m.
    detection_probability : float
        Probability of detecting a target in range on a scan.
    latency_s : float
        Delay from the scan to delivery, s (rounded to ticks).

    Attributes
    ----------
    scans, detections : int
    """

    channel = "radar"

    def __init__(self, tick: float, rng: np.random.Generator, *,
                 range_sigma_m: float | None = None, bearing_sigma_deg: float | None = None,
                 scan_period_s: float = 3.0, max_range_m: float = 12.0 * 1852.0,
                 detection_probability: float = 0.9, latency_s: float = 0.0) -> None:
        self.tick = float(tick)
        self.rng = rng
        self.sr = None if range_sigma_m is None else _nonneg("sensors.radar.range_sigma_m",
                                                             range_sigma_m)
        self.sb = None if bearing_sigma_deg is None else _nonneg(
            "sensors.radar.bearing_sigma_deg", bearing_sigma_deg)
        sp = float(scan_period_s)
        if not (math.isfinite(sp) and sp > 0):
            raise InputError(f"sensors.radar.scan_period_s = {scan_period_s!r}: expected > 0 s")
        self.period = period_ticks("sensors.radar.scan_period_s", 1.0 / sp, self.tick)
        self.max_range = _nonneg("sensors.radar.max_range_m", max_range_m)
        self.pd = _probability("sensors.radar.detection_probability", detection_probability)
        self.latency = round(_nonneg("sensors.radar.latency_s", latency_s) / self.tick)
        self.reset()

    def reset(self) -> None:
        """Empty the queue and zero the counts."""
        self._queue = _Queue()
        self.scans = 0
        self.detections = 0

    def reports(self, k: int, t: float, own: Mapping[str, float],
                targets: Sequence[TargetTruth]) -> list[TargetReport]:
        """Radar plots delivered at tick ``k``: a scan every ``scan_period_s``.

        Parameters
        ----------
        k : int
            Tick index.
        t : float
            Time of the tick, s.
        own : mapping
            True own state, keys ``x`` and ``y`` (m): the antenna position.
        targets : sequence of TargetTruth
        """
        if k % self.period == 0:
            self.scans += 1
            ox, oy = float(own["x"]), float(own["y"])
            for tg in targets:
                dx, dy = tg.x - ox, tg.y - oy
                rho = math.hypot(dx, dy)
                if rho > self.max_range:
                    continue
                if self.pd < 1.0 and self.rng.random() >= self.pd:
                    continue
                sr, sb = radar_sigmas(rho, self.sr, self.sb)
                n = self.rng.standard_normal(2)
                rm = max(0.0, rho + sr * n[0])
                b = (math.atan2(dy, dx) + sb * n[1]) % (2.0 * math.pi)
                self.detections += 1
                self._queue.push(k + self.latency,
                                 TargetReport("radar", float(t), None, range_m=rm, bearing=b))
        return self._queue.pop(k)


def build_target_sensors(section: Mapping[str, Any], tick: float,
                         rng: np.random.Generator) -> list[AISSensor | RadarSensor]:
    """The target sensors of a scenario's ``[sensors]`` table (its ``ais`` and ``radar`` tables).

    Parameters
    ----------
    section : mapping
        The ``[sensors]`` table; other channels' tables are ignored.
    tick : float
        Base tick, s.
    rng : numpy.random.Generator
        The run's generator: each sensor gets its own child generator
        (``rng.spawn``), AIS first, so adding a radar leaves the AIS draws alone.

    Returns
    -------
    list of AISSensor and RadarSensor

    Raises
    ------
    InputError
        An unknown key or a bad value.
    """
    out: list[AISSensor | RadarSensor] = []
    try:
        children = rng.spawn(2)
    except (TypeError, ValueError):  # a generator without a seed sequence: seeds from it
        children = [np.random.default_rng(int(v)) for v in rng.integers(0, 2**63, size=2)]
    for name, cls, defaults, child in (("ais", AISSensor, AIS_DEFAULTS, children[0]),
                                       ("radar", RadarSensor, RADAR_DEFAULTS, children[1])):
        if name not in section:
            continue
        table = {k: v for k, v in dict(section[name] or {}).items() if v is not None}
        table.pop("type", None)
        unknown = sorted(set(table) - set(defaults))
        if unknown:
            raise InputError(f"sensors.{name}: unknown key(s) {', '.join(unknown)}; expected "
                             f"{', '.join(defaults)}")
        kw = {_KEYWORDS[name][k]: v for k, v in {**defaults, **table}.items()}
        out.append(cls(tick, child, **kw))  # type: ignore[arg-type]
    return out
