"""An external heading autopilot that talks only NMEA 0183 over UDP.

It listens for the simulator's sentences (``workbench hils``), parses them with
pynmeagps, runs the workbench's heading PID (:class:`controllers.heading_pid.HeadingPID`,
the same control law as the in-process ``heading-pid`` controller) on the latest
heading (HDT) and rate of turn (ROT) towards the ordered heading (HSC), and
answers every tick sentence (``$PWBT``) with a rudder order (HTC, steering mode M)
and the tick acknowledgement (``$PWBA``). It stops at the end-of-run sentence
(``$PWBE``) or after ``--idle-timeout`` s without any sentence.

Numbers are read with the exact decimal rule of the simulator (degrees = value
in rad times 180/pi, read back with 50-digit decimals and one rounding), so in
lockstep this process reproduces the in-process run bit for bit.

Usage::

    python examples/nmea_autopilot.py --listen udp://127.0.0.1:10110 \
        --kp 3.1 --kd 95 --ki 0.02 --limit 0.61 --tf 3

and ``workbench hils SCENARIO --nmea-out udp://127.0.0.1:10110 --nmea-in
udp://127.0.0.1:10111``. Commands go back to the sender of the sentences unless
``--send udp://HOST:PORT`` is given.

It prints ``listening udp://HOST:PORT`` on the first line of stdout, and a JSON
line of counters at exit.
"""

from __future__ import annotations

import argparse
import json
import math
import socket
import sys
from decimal import Context, Decimal
from urllib.parse import urlsplit

from pynmeagps import GET, NMEAMessage, NMEAReader
from pynmeagps.exceptions import NMEAMessageError, NMEAParseError, NMEATypeError
from pynmeagps.nmeatypes_core import DE, IN

from controllers.heading_pid import HeadingPID

_CTX = Context(prec=50)
_DEG_PER_RAD = _CTX.divide(Decimal(180), Decimal(
    "3.14159265358979323846264338327950288419716939937510582097494459"))
_DEG_MIN_PER_RAD_S = _CTX.multiply(_DEG_PER_RAD, Decimal(60))
#: the simulator's proprietary sentences (manufacturer mnemonic WB) for pynmeagps
USER = {"WBT": {"tick": IN, "time": DE}, "WBA": {"tick": IN}, "WBE": {"tick": IN}}


def to_si(text: str, scale: Decimal, wrap: bool = False) -> float:
    """SI double of an NMEA decimal field (deg -> rad with ``scale`` = 180/pi)."""
    d = Decimal(text)
    if wrap and d >= 180:
        d = _CTX.subtract(d, Decimal(360))
    return float(_CTX.divide(d, scale))


def to_nmea(x: float, scale: Decimal) -> str:
    """Shortest decimal text of ``x * scale`` that :func:`to_si` reads back exactly."""
    if x == 0.0:
        return "0"
    d = _CTX.multiply(Decimal(x), scale)
    text = ""
    for digits in range(17, 41):
        text = format(Context(prec=digits).plus(d), "f")
        if "." in text:
            text = text.rstrip("0").rstrip(".")
        if to_si(text, scale) == x:
            break
    return text


def udp(url: str) -> tuple[str, int]:
    """(host, port) of ``udp://HOST:PORT`` (loopback when HOST is empty)."""
    p = urlsplit(url)
    if p.scheme != "udp" or p.port is None:
        raise SystemExit(f"{url!r}: expected udp://HOST:PORT")
    return p.hostname or "127.0.0.1", p.port


def main() -> int:
    """Run the autopilot until the end of the run."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--listen", default="udp://127.0.0.1:10110")
    ap.add_argument("--send", default=None,
                    help="where commands go (default: back to the sender of the sentences)")
    ap.add_argument("--kp", type=float, required=True, help="heading gain, -")
    ap.add_argument("--kd", type=float, required=True, help="yaw-rate gain, s")
    ap.add_argument("--ki", type=float, required=True, help="integral gain, 1/s")
    ap.add_argument("--limit", type=float, required=True, help="rudder limit, rad")
    ap.add_argument("--tf", type=float, default=0.0, help="low-pass time constant, s")
    ap.add_argument("--idle-timeout", type=float, default=10.0, help="s without input")
    a = ap.parse_args()
    pid = HeadingPID(a.kp, a.kd, a.ki, a.limit, a.tf)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    counts = {"received": 0, "parse_errors": 0, "ticks": 0, "orders": 0}
    try:
        sock.bind(udp(a.listen))
        sock.settimeout(a.idle_timeout)
        host, port = sock.getsockname()
        print(f"listening udp://{host}:{port}", flush=True)
        dest = udp(a.send) if a.send else None
        psi = r = psi_d = None
        while True:
            try:
                raw, sender = sock.recvfrom(65535)
            except TimeoutError:
                break
            if a.send is None:
                dest = sender
            counts["received"] += 1
            try:
                msg = NMEAReader.parse(raw, userdefined=USER)
            except (NMEAParseError, NMEAMessageError, NMEATypeError):
                counts["parse_errors"] += 1
                continue
            if msg is None:
                continue
            ident = msg.talker + msg.msgID
            if msg.msgID == "HDT":
                psi = to_si(msg.payload[0], _DEG_PER_RAD, wrap=True)
            elif msg.msgID == "ROT" and msg.payload[1] == "A":
                r = to_si(msg.payload[0], _DEG_MIN_PER_RAD_S)
            elif msg.msgID == "HSC" and msg.payload[0]:
                psi_d = to_si(msg.payload[0], _DEG_PER_RAD, wrap=True)
            elif ident == "PWBE":
                break
            elif ident == "PWBT":
                counts["ticks"] += 1
                k, t = msg.payload[0], float(msg.payload[1])
                if psi is not None:
                    est = {"psi": psi} if r is None else {"psi": psi, "r": r}
                    ref = {} if psi_d is None else {"psi_d": psi_d}
                    delta = pid.step(t, est, ref)["delta"]
                    side = "L" if math.copysign(1.0, delta) < 0 else "R"
                    htc = NMEAMessage("AG", "HTC", GET, payload=[
                        "V", to_nmea(abs(delta), _DEG_PER_RAD), side, "M", "", "", "", "", "",
                        "", "", "", "T", "C"])
                    sock.sendto(htc.serialize(), dest)
                    counts["orders"] += 1
                ack = NMEAMessage("P", "WBA", GET, userdefined=USER, payload=[k])
                sock.sendto(ack.serialize(), dest)
    finally:
        sock.close()
    print(json.dumps(counts), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
