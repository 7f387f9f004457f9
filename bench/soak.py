"""Soak: the service against the simulated copter, a fence change every `--interval` s for `--minutes`.

    .venv/bin/python bench/soak.py [--minutes 10] [--interval 20] [--loss 0.1] [--both]

The fence alternates between the demo survey's and the same with one more exclusion circle across
a survey lane (as a ground station would upload it). Prints, per run (clean link, and with `--loss`
packet loss each way when `--both`): fence changes, changes replanned (verified plans for a fence
other than the previous plan's; changes that came while a pass ran are merged into the next), passes, verified uploads, replans of its own
upload (passes beyond one per change with no change behind them), restored / failed uploads,
link errors, and RSS and open file-descriptor growth over the run (first minute excluded: imports
and caches).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import logging
import os
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sitl_tests"))

from service_fixtures import demo_plan, fast_config, free_udp_port  # noqa: E402

from companion.mavlink.items import MissionItem  # noqa: E402
from companion.mavlink.mission import MissionType  # noqa: E402
from companion.service.service import PassStatus, Service  # noqa: E402
from companion.sim import SimConfig, SimVehicle  # noqa: E402


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def fds() -> int:
    return len(os.listdir("/proc/self/fd"))


@dataclass(frozen=True)
class PassFacts:
    """What the soak counts of one pass (the service keeps only its last few results)."""

    status: PassStatus
    zones: int | None  # the verified plan's zone count (None: no verified plan)
    uploaded: bool
    total_s: float


def _facts(p) -> PassFacts:
    verified = p.status is PassStatus.UPLOADED and p.planned
    zones = len(p.planned.world.zones) if verified else None
    return PassFacts(p.status, zones, p.upload is not None and p.upload.ok, p.timings_s.get("total", 0.0))


async def _record(service: Service, out: list[PassFacts]) -> None:
    """Append the facts of every new pass to `out`, by the service's count of passes ever kept."""
    while True:
        new = service.passes.appended - len(out)
        if new > 0:
            out.extend(_facts(p) for p in list(service.passes)[-new:])
        await asyncio.sleep(0.2)


def _zones(passes: list[PassFacts]) -> list[int]:
    """The zone count of every verified plan, in order."""
    return [p.zones for p in passes if p.zones is not None]


def _fences():
    plan = demo_plan()
    m3, m5 = plan.mission[3], plan.mission[5]
    circle = MissionItem(
        0, 5004, frame=0, params=(40.0, 0, 0, 0),
        lat_deg=(m3.lat_deg + m5.lat_deg) / 2, lon_deg=(m3.lon_deg + m5.lon_deg) / 2, mission_type=1,
    )  # fmt: skip
    return plan, [list(plan.fence), [*plan.fence, circle]]


async def soak(minutes: float, interval_s: float, loss: float) -> dict[str, float]:
    plan, fences = _fences()
    sim = SimVehicle(SimConfig(profile="copter", home=plan.home, seed=1))
    sim.set_param("FENCE_TYPE", 5)
    await sim.start(f"udpin:127.0.0.1:{free_udp_port()}")
    sim.set_plan(MissionType.FENCE, fences[0])
    sim.set_plan(MissionType.MISSION, plan.mission)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = fast_config(f"udpout:127.0.0.1:{sim.address[1]}", Path(tmp) / "backups")
        cfg = replace(cfg, backup=replace(cfg.backup, keep=5), watch=replace(cfg.watch, poll_interval_s=1.0))
        service = Service(cfg)
        stop = asyncio.Event()
        task = asyncio.create_task(service.run(stop))
        passes: list[PassFacts] = []
        recorder = asyncio.create_task(_record(service, passes))
        t_end = time.monotonic() + minutes * 60
        changes = 0
        rss0 = fd0 = None
        t_start = time.monotonic()
        try:
            async with asyncio.timeout(120):
                while not passes:
                    await asyncio.sleep(0.1)
            sim.faults.drop_in = sim.faults.drop_out = loss
            k = 0
            while time.monotonic() < t_end:
                if rss0 is None and time.monotonic() - t_start > 60:
                    rss0, fd0 = rss_mb(), fds()
                k += 1
                sim.set_plan(MissionType.FENCE, fences[k % 2])  # the ground station's new fence
                changes += 1
                await asyncio.sleep(min(interval_s, max(0.0, t_end - time.monotonic())))
            # the last change's pass may still run: wait (90 s at most) for the plan of the last fence
            want = _zones(passes[:1])[0] + k % 2  # fences[1] has one zone more than fences[0]
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(90):
                    while (_zones(passes) or [None])[-1] != want:
                        await asyncio.sleep(0.2)
        finally:
            stop.set()
            await asyncio.wait_for(task, 30)
            await asyncio.sleep(0.3)  # the recorder sees the last pass
            recorder.cancel()
            await sim.stop()
        statuses = [p.status for p in passes]
        # every verified plan's zone count: the fence alternates 5 / 6 zones, so a plan for a new fence
        # shows as a change of count; the same count twice running is a replan with nothing new behind it
        zones = _zones(passes)
        replanned = sum(1 for a, b in zip(zones, zones[1:]) if a != b)
        own_replans = sum(1 for a, b in zip(zones, zones[1:]) if a == b)
        pass_s = [p.total_s for p in passes]
        if rss0 is None:
            rss0, fd0 = rss_mb(), fds()
        return {
            "minutes": minutes,
            "loss": loss,
            "fence changes": changes,
            "changes replanned": replanned,
            "changes merged (a newer one came while a pass ran)": changes - replanned,
            "slowest pass s": round(max(pass_s, default=0.0), 1),
            "passes": len(statuses),
            "verified uploads": sum(1 for p in passes if p.uploaded),
            "replans of its own upload": own_replans,
            "restored": statuses.count(PassStatus.RESTORED),
            "failed": statuses.count(PassStatus.FAILED),
            "link errors": statuses.count(PassStatus.LINK_ERROR),
            "RSS MB (end)": round(rss_mb(), 1),
            "RSS growth MB (after the first minute)": round(rss_mb() - rss0, 2),
            "fd growth": fds() - (fd0 or 0),
        }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--interval", type=float, default=20.0, help="seconds between fence changes")
    ap.add_argument("--loss", type=float, default=0.1, help="packet loss each way in the lossy run")
    ap.add_argument("--both", action="store_true", help="a clean run, then a lossy one")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    runs = [0.0, args.loss] if args.both else [args.loss]
    for loss in runs:
        figures = asyncio.run(soak(args.minutes, args.interval, loss))
        print(
            f"soak, {args.minutes:g} min, a fence change every {args.interval:g} s, loss {loss:.0%} each way:"
        )
        for key, value in figures.items():
            print(f"  {key}: {value}")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
