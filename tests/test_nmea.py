"""NMEA 0183 framing and exact number fields (workbench.io.nmea).

References: the checksum is the XOR of the characters between '$' and '*'
(NMEA 0183 / IEC 61162-1); pynmeagps (an independent implementation) is the
cross-check for framing and checksums.
"""

from __future__ import annotations

import math
import re
import struct

import numpy as np
import pytest

pynmeagps = pytest.importorskip("pynmeagps")

from workbench.io.nmea import (  # noqa: E402
    MAX_LENGTH,
    SentenceError,
    checksum,
    exact_field,
    exact_value,
    parse,
    sentence,
)


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def test_checksum_matches_pynmeagps_and_a_published_sentence():
    # the GGA example sentence published with many NMEA parsers (e.g. the Rust nmea crate docs)
    assert checksum("GPGGA,092750.000,5321.6802,N,00630.3372,W,1,8,1.03,61.7,M,55.2,M,,") == "76"
    from pynmeagps.nmeahelpers import calc_checksum

    rng = np.random.default_rng(3)
    for _ in range(200):
        body = "HEHDT," + ",".join(str(v) for v in rng.uniform(-400, 400, rng.integers(1, 5)))
        assert checksum(body) == calc_checksum(body)


def test_sentence_round_trip_and_pynmeagps_parses_it():
    s = sentence("HEHDT", ["123.5", "T"])
    assert s.endswith("\r\n") and s.startswith("$HEHDT,123.5,T*")
    msg = pynmeagps.NMEAReader.parse(s.encode())
    assert msg.headingT == 123.5
    p = parse(s)
    assert (p.address, p.talker, p.formatter, p.fields) == ("HEHDT", "HE", "HDT", ("123.5", "T"))
    q = parse(sentence("PWBC", ["n", "60"]))
    assert q.proprietary and q.talker == "P" and q.formatter == "WBC"


@pytest.mark.parametrize("raw, why", [
    (b"HEHDT,1,T*2E", "does not start"),
    (b"$HEHDT,1.0,T*00", "checksum"),
    (b"$HEHDT,1.0,T", "no '*hh'"),
    (b"$HEHDT,1.0,T*2E" + b"\xff", "not ASCII"),
    (("$HEHDT," + "1" * 90 + ",T*00").encode(), "characters"),
    (f"$hehdt,1,T*{checksum('hehdt,1,T')}".encode(), "address"),
])
def test_parse_rejects_malformed(raw, why):
    with pytest.raises(SentenceError, match=re.escape(why)):
        parse(raw)


def test_sentence_refuses_reserved_characters_and_overlength():
    with pytest.raises(SentenceError, match="reserved"):
        sentence("HEHDT", ["1*2", "T"])
    with pytest.raises(SentenceError, match="82"):
        sentence("HEHDT", ["1" * 80])
    assert MAX_LENGTH == 82


@pytest.mark.parametrize("unit, wrap", [("deg", 360), ("deg", 0), ("deg/min", 0), ("rpm", 0),
                                        ("rpm/rad", 0), ("kn", 0), ("km/h", 0), ("1", 0)])
def test_exact_fields_round_trip_bit_for_bit(unit, wrap):
    """Invariant: exact_value(exact_field(x)) is x, for headings in [-pi, pi) and any sign."""
    rng = np.random.default_rng(7)
    lo = -math.pi if wrap else -50.0
    xs = np.concatenate([rng.uniform(lo, -lo, 3000), rng.normal(0, 1e-4, 1000),
                         rng.normal(0, 1e-9, 300), [0.0, -math.pi]])
    for x in xs.tolist():
        text = exact_field(x, unit, wrap)
        assert "e" not in text.lower() and len(text) <= 40
        assert bits(exact_value(text, unit, wrap)) == bits(x) or x == 0.0
        # a plain float reader gets the value in the wire unit to about one ulp
        if unit == "deg" and not wrap:
            assert float(text) == pytest.approx(math.degrees(x), rel=1e-15, abs=1e-300)


def test_exact_field_wraps_headings_and_rejects_bad_numbers():
    assert exact_field(-math.pi / 2, "deg", wrap=360) == "270"
    assert exact_value("270", "deg", wrap=360) == -math.pi / 2
    assert exact_field(math.nan) == ""
    assert exact_field(1e-300) == "0"  # below 1e-15 deg: zero (documented exception)
    for bad in ("", "1e5", "NaN", "1.2.3", " 1"):
        with pytest.raises(SentenceError, match="decimal"):
            exact_value(bad)
