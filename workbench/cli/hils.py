"""``workbench hils SCENARIO``: the scenario's plant and sensors, the controller outside (NMEA/UDP).

The simulator writes the sensor and feedback sentences to ``--nmea-out`` and
reads the commands (HTC, ``$PWBC``, ``$PWBA``) on ``--nmea-in`` (see
``docs/hils.md``). ``--lockstep`` (default) waits for each control tick's
acknowledgement; ``--realtime FACTOR`` keeps the wall clock.

JSON (``--json``): the keys of ``workbench run --json`` plus ``hils``: ``mode``,
``realtime_factor``, ``listen``, ``send_to``, ``control_ticks``,
``sentences_sent`` (per address), ``sentences_unsendable`` (longer than 82
characters, skipped), ``datagrams_sent``, ``send_errors``, ``input``
(received, commands, malformed, rejected, ignored, acks, stale_acks,
lockstep_timeouts), ``overruns``, ``max_lateness_s``, ``watchdog_s``,
``failsafe``, ``events`` (watchdog and lockstep events with time), ``errors``
(the first 20 rejected or malformed inputs). Exit status 1 when the run did not
finish ``ok``.
"""

from __future__ import annotations

import argparse
import sys

from workbench.cli.common import add_json_flag, emit_json, print_table


def register(p: argparse.ArgumentParser) -> None:
    """Add the options of ``hils``."""
    p.add_argument("scenario", help="built-in scenario name or TOML path")
    p.add_argument("--nmea-out", required=True, metavar="udp://HOST:PORT",
                   help="where the sensor and feedback sentences go")
    p.add_argument("--nmea-in", required=True, metavar="udp://HOST:PORT",
                   help="local address the commands arrive at (port 0: any free port)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", action="store_true",
                      help="wait for each control tick's acknowledgement (default)")
    mode.add_argument("--realtime", type=float, default=None, metavar="FACTOR",
                      help="pace by the wall clock, FACTOR simulated s per wall s")
    p.add_argument("--duration", type=float, default=None, help="simulated time, s "
                   "(default: the scenario's)")
    p.add_argument("--seed", type=int, default=None, help="seed (default: [scenario].seed)")
    p.add_argument("--watchdog", type=float, default=2.0,
                   help="simulated s without a valid command before the failsafe (default 2)")
    p.add_argument("--failsafe", default="amidships", choices=("hold", "amidships", "stop"),
                   help="failsafe action (default amidships)")
    p.add_argument("--tick-timeout", type=float, default=5.0,
                   help="lockstep: wall s to wait for one tick's acknowledgement (default 5)")
    p.add_argument("--control-rate", type=float, default=None,
                   help="control tick rate, Hz (default: the scenario controller's, else 10)")
    p.add_argument("--feedback-rate", type=float, default=10.0,
                   help="rate of the RSA and RPM sentences, Hz (default 10)")
    p.add_argument("--origin", type=float, nargs=2, default=(0.0, 0.0),
                   metavar=("LAT_DEG", "LON_DEG"), help="position of the scenario origin, deg")
    p.add_argument("--out", default=None, help="write log.npz, result.json, scenario copy and "
                   "hils.json here")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow addresses that are not loopback")
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Open the link, run the scenario, print the summary."""
    from workbench.io.hils import HilsOptions, UdpLink, parse_udp_url, run_hils

    opt = HilsOptions(
        mode="realtime" if args.realtime is not None else "lockstep",
        factor=args.realtime if args.realtime is not None else 1.0,
        watchdog_s=args.watchdog, failsafe=args.failsafe, tick_timeout_s=args.tick_timeout,
        control_rate_hz=args.control_rate, feedback_rate_hz=args.feedback_rate,
        origin=(args.origin[0], args.origin[1]))
    opt.check()
    listen = parse_udp_url(args.nmea_in, "--nmea-in", args.allow_remote, allow_port0=True)
    dest = parse_udp_url(args.nmea_out, "--nmea-out", args.allow_remote)
    with UdpLink(listen, dest) as link:
        print(f"workbench hils: commands on {link.listen.url()}, sentences to {dest.url()}",
              file=sys.stderr, flush=True)
        out = run_hils(args.scenario, link, opt, seed=args.seed, duration=args.duration,
                       out_dir=args.out)
    res = out.result
    if args.json:
        emit_json(out.summary())
    else:
        h = out.hils
        print(f"{res.scenario} (seed {res.seed}) over NMEA, {h['mode']}: {res.status}; "
              f"{res.duration_s:.1f} s simulated in {res.wall_s:.3f} s; "
              f"{h['control_ticks']} control ticks, overruns {h['overruns']}")
        if res.message:
            print(res.message)
        print_table([[k, v] for k, v in h["input"].items()], ["input", "count"])
        for e in h["events"]:
            print(f"t = {e['t']:.6g} s: {e['event']}: {e['detail']}")
        print_table([[k, v] for k, v in res.metrics.items()], ["metric", "value"])
        for f in res.files:
            print(f"wrote {f}")
    return 0 if res.status == "ok" else 1
