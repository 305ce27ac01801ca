"""Hardware in the loop over NMEA 0183 / UDP (workbench.io.hils, examples/nmea_autopilot.py).

Only 127.0.0.1 is used; every loop is bounded by timeouts; every socket and
process is closed in the fixtures' teardown.
"""

from __future__ import annotations

import json
import math
import socket
import struct
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pynmeagps")

from plants.errors import InputError  # noqa: E402
from workbench.io.hils import (  # noqa: E402
    Endpoint,
    HilsOptions,
    UdpLink,
    parse_udp_url,
    run_hils,
)
from workbench.io.nmea import exact_field, exact_value, parse, sentence  # noqa: E402
from workbench.sim.engine import build, run  # noqa: E402
from workbench.sim.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "nmea_autopilot.py"
LOOP = "127.0.0.1"


def bits(v):
    return struct.pack("<d", float(v))


def same_metrics(a: dict, b: dict) -> bool:
    """Bit-for-bit equality of two metric dicts (NaN equal to NaN of the same bits)."""
    if a.keys() != b.keys():
        return False
    return all((bits(a[k]) == bits(b[k])) if isinstance(a[k], float) else a[k] == b[k]
               for k in a)


def start_example(pid, extra=()):
    """The external autopilot process, listening on a free loopback port."""
    cmd = [sys.executable, str(EXAMPLE), "--listen", f"udp://{LOOP}:0",
           "--kp", repr(pid.Kp), "--kd", repr(pid.Kd), "--ki", repr(pid.Ki),
           "--limit", repr(pid.limit), "--tf", repr(pid.Tf), "--idle-timeout", "20", *extra]
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    line = p.stdout.readline()
    if not line.startswith("listening"):
        p.kill()
        raise AssertionError(f"example did not start: {line!r} {p.stderr.read()}")
    port = int(line.split()[1].rsplit(":", 1)[1])
    return p, Endpoint(LOOP, port)


@pytest.fixture
def link():
    lk = UdpLink(Endpoint(LOOP, 0))
    yield lk
    lk.close()


class FakeController:
    """In-thread controller: answers each $PWBT with the sentences ``reply(k, t)`` returns."""

    def __init__(self, reply):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((LOOP, 0))
        self.sock.settimeout(10.0)
        self.addr = Endpoint(LOOP, self.sock.getsockname()[1])
        self.reply = reply
        self.seen: dict[str, int] = {}
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        try:
            while True:
                raw, sender = self.sock.recvfrom(65535)
                s = parse(raw)
                self.seen[s.address] = self.seen.get(s.address, 0) + 1
                if s.address == "PWBE":
                    return
                if s.address == "PWBT":
                    k, t = int(s.fields[0]), float(s.fields[1])
                    for out in self.reply(k, t):
                        self.sock.sendto(out if isinstance(out, bytes) else out.encode(), sender)
        except (TimeoutError, OSError):
            return

    def close(self):
        self.thread.join(timeout=15.0)
        self.sock.close()


def ack(k):
    return sentence("PWBA", [str(k)])


def htc_rudder(delta):
    side = "L" if math.copysign(1.0, delta) < 0 else "R"
    return sentence("AGHTC", ["V", exact_field(abs(delta)), side, "M", "", "", "", "", "", "",
                              "", "", "T", "C"])


# ----------------------------------------------------------------------------- lockstep
def test_lockstep_external_process_reproduces_in_process_run_bit_for_bit(link):
    """The NMEA autopilot process (heading PID over HDT/ROT/HSC, pynmeagps parsing) in
    lockstep gives the same states, rudder and metrics as ``workbench run`` with the
    in-process heading-pid controller on the same scenario and seed: reference = the
    in-process run itself, compared bit for bit."""
    sc = "cargo-nomoto2-heading"
    ref = run(sc)
    pid = build(sc).controller
    proc, addr = start_example(pid)
    try:
        link.connect(addr)
        out = run_hils(sc, link, HilsOptions(mode="lockstep", tick_timeout_s=10.0))
        stdout, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    res = out.result
    assert res.status == "ok", res.message
    assert np.array_equal(res.log.X, ref.log.X)
    assert np.array_equal(res.log.U_cmd, ref.log.U_cmd)
    assert np.array_equal(res.log.U_act, ref.log.U_act)
    assert math.isfinite(ref.metrics["heading_error_rms_deg"])
    assert same_metrics(res.metrics, ref.metrics)
    h = out.hils
    n_ticks = round(600.0 / 0.1) + 1
    assert h["control_ticks"] == n_ticks and h["input"]["acks"] == n_ticks
    assert h["input"]["malformed"] == 0 and h["input"]["lockstep_timeouts"] == 0
    assert h["events"] == []
    # every sensor sentence at its sensor's rate (heading and rot 10 Hz, tick 0.1 s)
    assert h["sentences_sent"]["HEHDT"] == n_ticks and h["sentences_sent"]["TIROT"] == n_ticks
    counts = json.loads(stdout.strip().splitlines()[-1])
    assert counts["parse_errors"] == 0 and counts["orders"] == n_ticks


def test_malformed_and_bad_checksums_are_counted_and_ignored(link):
    """Each tick the controller sends garbage, a bad checksum, an unknown steering mode
    and a valid rudder order: the counts are exact and the valid order is applied."""
    order = math.radians(5.0)

    def reply(k, t):
        good = htc_rudder(order)
        bad_sum = good[:-4] + ("00" if good[-4:-2] != "00" else "11") + "\r\n"
        return [b"\xff\xfe not nmea", bad_sum, "$GARBAGE\r\n",
                sentence("AGHTC", ["V", "1", "R", "Q", "", "", "", "", "", "", "", "", "T", "C"]),
                good, ack(k)]

    fake = FakeController(reply)
    try:
        link.connect(fake.addr)
        out = run_hils("cargo-nomoto2-heading", link, HilsOptions(), duration=5.0)
    finally:
        fake.close()
    n = 51
    c = out.hils["input"]
    assert out.result.status == "ok"
    assert c["malformed"] == 3 * n and c["rejected"] == n and c["commands"] == n
    assert c["acks"] == n and c["lockstep_timeouts"] == 0
    assert np.all(out.result.log.series("cmd.delta") == order)  # exact codec
    assert fake.seen["PWBT"] == n and fake.seen["PWBE"] == 1


def test_watchdog_applies_failsafe_and_logs_it(link):
    """Orders stop after t = 1 s; with a 0.5 s watchdog the failsafe (amidships) acts at
    the first control tick more than 0.5 s after the last order (t = 1.6 s) and the
    rudder command is zero from then on."""
    order = math.radians(10.0)

    def reply(k, t):
        return ([htc_rudder(order)] if t <= 1.0 else []) + [ack(k)]

    fake = FakeController(reply)
    try:
        link.connect(fake.addr)
        out = run_hils("cargo-nomoto2-heading", link,
                       HilsOptions(watchdog_s=0.5, failsafe="amidships"), duration=3.0)
    finally:
        fake.close()
    ev = out.hils["events"]
    assert [e["event"] for e in ev] == ["failsafe"]
    assert ev[0]["t"] == pytest.approx(1.6, abs=1e-9)
    log = out.result.log
    d = log.series("cmd.delta")
    t = log.time
    assert np.all(d[(t > 0.05) & (t < 1.55)] == order) and np.all(d[t > 1.65] == 0.0)
    assert np.all(log.series("diag.failsafe")[t > 1.65] == 1.0)


def test_heading_order_steers_with_the_scenario_controller(link):
    """HTC in heading mode (H, 10 deg) overrides the scenario's heading steps (0, then 20
    deg at 50 s): the scenario's heading PID steers the ship to 10 deg."""

    def reply(k, t):
        return [sentence("AGHTC", ["V", "", "", "H", "", "", "", "", "", "10", "", "", "T", "C"]),
                ack(k)]

    fake = FakeController(reply)
    try:
        link.connect(fake.addr)
        out = run_hils("cargo-nomoto2-heading", link, HilsOptions(), duration=250.0)
    finally:
        fake.close()
    psi = out.result.log.state("psi")
    assert math.degrees(psi[-1]) == pytest.approx(10.0, abs=1.0)
    assert out.hils["input"]["commands"] == out.hils["control_ticks"]


def test_propeller_order_and_feedback_sentences(link):
    """$PWBC sets the propeller revolutions exactly (rev/min on the wire); the RPM
    feedback sentence reports the actual value in rev/min."""
    n_cmd = 1.25  # rev/s

    def reply(k, t):
        return [sentence("PWBC", ["n", exact_field(n_cmd, "rpm")]), ack(k)]

    fake = FakeController(reply)
    try:
        link.connect(fake.addr)
        out = run_hils("kvlcc2-heading-autopilot", link, HilsOptions(), duration=2.0)
    finally:
        fake.close()
    log = out.result.log
    assert np.all(log.series("cmd.n") == n_cmd)
    sent = out.hils["sentences_sent"]
    assert sent["ERRPM"] == 21 and sent["IIRSA"] == 21  # 10 Hz feedback, ticks 0..20
    assert sent["GPGGA"] == 2  # GNSS 1 Hz with 0.2 s latency: fixes of t = 0 and 1 s
    assert sent["WIMWV"] == 3 and sent["VWVHW"] == 3  # wind and log at 1 Hz, no latency: 0, 1, 2 s
    assert exact_value(exact_field(n_cmd, "rpm"), "rpm") == n_cmd


def test_realtime_pacing_and_overruns(link):
    """Real time: 2 s simulated at factor 10 takes at least 0.2 s of wall time; at factor
    1e6 (1e-7 s per tick) every tick overruns."""

    def reply(k, t):
        return [htc_rudder(0.0)]

    fake = FakeController(reply)
    try:
        link.connect(fake.addr)
        slow = run_hils("cargo-nomoto2-heading", link, HilsOptions(mode="realtime", factor=10.0),
                        duration=2.0)
        fast = run_hils("cargo-nomoto2-heading", link, HilsOptions(mode="realtime", factor=1e6),
                        duration=2.0)
    finally:
        fake.close()
    assert slow.result.wall_s >= 0.2 * 0.99
    assert slow.hils["mode"] == "realtime" and slow.hils["input"]["lockstep_timeouts"] == 0
    assert fast.hils["overruns"] >= 15  # of 20 ticks
    assert fast.hils["max_lateness_s"] > 0.0


# ----------------------------------------------------------------------------- input checks
def test_addresses_are_loopback_unless_allowed():
    assert parse_udp_url("udp://:10110", "--nmea-in") == Endpoint("127.0.0.1", 10110)
    with pytest.raises(InputError, match="not a loopback"):
        parse_udp_url("udp://192.0.2.1:10110", "--nmea-out")
    assert parse_udp_url("udp://192.0.2.1:10110", "--nmea-out", allow_remote=True).host \
        == "192.0.2.1"
    for bad in ("tcp://127.0.0.1:1", "udp://127.0.0.1", "udp://127.0.0.1:0", "udp://127.0.0.1:70000"):
        with pytest.raises(InputError, match="--nmea-out"):
            parse_udp_url(bad, "--nmea-out")


def test_options_are_checked():
    for kw, word in (({"mode": "fast"}, "mode"), ({"factor": 0.0}, "factor"),
                     ({"failsafe": "anchor"}, "failsafe"), ({"watchdog_s": -1.0}, "watchdog_s"),
                     ({"origin": (95.0, 0.0)}, "origin")):
        with pytest.raises(InputError, match=word):
            HilsOptions(**kw).check()


def test_cli_hils_json_with_the_example(tmp_path):
    """``workbench hils --json`` end to end with the example replying to the sender."""
    pid = build(load_scenario("cargo-nomoto2-heading")).controller
    proc, addr = start_example(pid)
    try:
        cli = subprocess.run(
            [sys.executable, "-m", "workbench", "hils", "cargo-nomoto2-heading",
             "--nmea-out", addr.url(), "--nmea-in", f"udp://{LOOP}:0", "--lockstep",
             "--duration", "10", "--json"],
            capture_output=True, text=True, timeout=120, env={"PYTHONPATH": str(ROOT),
                                                              "PATH": "/usr/bin:/bin"})
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert cli.returncode == 0, cli.stderr
    doc = json.loads(cli.stdout)
    ref = run(load_scenario("cargo-nomoto2-heading").with_overrides({"scenario.duration": 10.0}))
    assert doc["status"] == "ok" and doc["hils"]["mode"] == "lockstep"
    assert doc["hils"]["input"]["acks"] == 101
    assert doc["metrics"]["rudder_rms_deg"] == ref.metrics["rudder_rms_deg"]


def test_scenario_observer_runs_at_its_own_rate_as_in_process(link):
    """The tap feeds the scenario's observer (a GNSS-heading EKF, here at 2 Hz with a 5 Hz
    GNSS and 5 Hz control) exactly as the engine does in process: an external controller
    that replays the in-process LOS rudder orders reproduces the states and every
    estimate series bit for bit (reference: the in-process run)."""
    sc = load_scenario("kvlcc2-los-gnss-ekf").with_overrides(
        {"scenario.duration": 60.0, "observer.rate_hz": 2.0, "controller.rate_hz": 5.0})
    ref = run(sc)
    orders = ref.log.series("cmd.delta")

    def reply(k, t):
        return [htc_rudder(float(orders[k])), ack(k)]

    fake = FakeController(reply)
    try:
        link.connect(fake.addr)
        out = run_hils(sc, link, HilsOptions())
    finally:
        fake.close()
    log = out.result.log
    assert out.hils["control_ticks"] == 301
    assert np.array_equal(log.X, ref.log.X)
    est = [n for n in ref.log.names() if n.startswith("est.")]
    assert len(est) >= 4
    for name in est:
        a, b = log.series(name), ref.log.series(name)
        assert np.array_equal(a, b, equal_nan=True), name


@pytest.mark.parametrize("action", ["hold", "stop"])
def test_failsafe_hold_keeps_and_stop_zeroes_every_order(link, action):
    """kvlcc2: rudder 10 deg and propeller 1.25 rev/s until t = 1 s, then only acks; with a
    0.5 s watchdog from t = 1.6 s ``hold`` keeps both orders and ``stop`` sets rudder and
    propeller to 0."""
    order, n_cmd = math.radians(10.0), 1.25

    def reply(k, t):
        cmds = [htc_rudder(order), sentence("PWBC", ["n", exact_field(n_cmd, "rpm")])]
        return (cmds if t <= 1.0 else []) + [ack(k)]

    fake = FakeController(reply)
    try:
        link.connect(fake.addr)
        out = run_hils("kvlcc2-heading-autopilot", link,
                       HilsOptions(watchdog_s=0.5, failsafe=action), duration=3.0)
    finally:
        fake.close()
    log = out.result.log
    t = log.time
    after = t > 1.65
    assert [e["event"] for e in out.hils["events"]] == ["failsafe"]
    want_d, want_n = (order, n_cmd) if action == "hold" else (0.0, 0.0)
    assert np.all(log.series("cmd.delta")[after] == want_d)
    assert np.all(log.series("cmd.n")[after] == want_n)
    assert np.all(log.series("cmd.n")[(t > 0.05) & (t < 1.55)] == n_cmd)


def test_silent_controller_times_out_then_runs_free(link, tmp_path):
    """A controller that never answers: three lockstep timeouts (0.05 s each), then the
    run goes on without waiting, the watchdog's failsafe acts, and the results are
    written with ``out_dir``."""
    silent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    silent.bind((LOOP, 0))
    try:
        link.connect(Endpoint(LOOP, silent.getsockname()[1]))
        out = run_hils("cargo-nomoto2-heading", link,
                       HilsOptions(tick_timeout_s=0.05, watchdog_s=1.0), duration=3.0,
                       out_dir=tmp_path)
    finally:
        silent.close()
    h = out.hils
    assert out.result.status == "ok" and out.result.duration_s == pytest.approx(3.0)
    assert h["input"]["lockstep_timeouts"] == 3 and h["input"]["received"] == 0
    assert [e["event"] for e in h["events"]] == ["lockstep lost", "failsafe"]
    assert np.all(out.result.log.series("cmd.delta")[out.result.log.time > 1.05] == 0.0)
    doc = json.loads((tmp_path / "hils.json").read_text())
    assert doc["input"]["lockstep_timeouts"] == 3
    assert (tmp_path / "log.npz").is_file()
