"""Mission transfer figures on loopback against the simulated vehicle.

    /work/venv/bin/python bench/mavlink_loss.py [--tries 50] [--loss 0.2] [--items 50] [--timeout 0.3]

Prints: 50-item upload and download time on a clean link; the success rate
of upload + download over `--tries` tries with `--loss` packet loss each way
(plus duplicates and reordering); and how long a dead link takes to report
TIMEOUT with the spec's defaults (1.5 s, 5 retries) and with `--timeout`.
"""

from __future__ import annotations

import argparse
import asyncio
import socket
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sitl_tests"))

from plans_fixtures import mission  # noqa: E402

from companion.mavlink.connection import ConnectConfig, connect  # noqa: E402
from companion.mavlink.mission import MissionError, MissionType, TransferConfig  # noqa: E402
from companion.sim import MissionServerConfig, SimConfig, SimVehicle  # noqa: E402
from companion.transfer.compare import plans_equal  # noqa: E402


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def session(sim_config: SimConfig, transfer: TransferConfig):
    sim = await SimVehicle(sim_config).start(f"udpin:127.0.0.1:{free_port()}")
    conn = await connect(f"udpout:127.0.0.1:{sim.address[1]}", ConnectConfig(transfer=transfer))
    return sim, conn


async def clean_times(n_items: int, repeats: int = 5) -> tuple[float, float]:
    sim, conn = await session(SimConfig(), TransferConfig())
    items = mission(sim.home, n_items)
    up, down = [], []
    try:
        for _ in range(repeats):
            t = time.perf_counter()
            await conn.mission.upload(items)
            up.append(time.perf_counter() - t)
            t = time.perf_counter()
            got = await conn.mission.download()
            down.append(time.perf_counter() - t)
            assert plans_equal(items, got, MissionType.MISSION, conn.autopilot)
    finally:
        await conn.close()
        await sim.stop()
    return statistics.median(up), statistics.median(down)


async def lossy_tries(
    tries: int, loss: float, n_items: int, timeout_s: float
) -> tuple[int, int, int, list[float]]:
    ok_up = ok_both = 0
    times = []
    for seed in range(tries):
        cfg = SimConfig(seed=seed, missions=MissionServerConfig(rerequest_s=timeout_s * 0.8, abandon_s=8.0))
        sim, conn = await session(cfg, TransferConfig(timeout_s=timeout_s, retries=5))
        items = mission(sim.home, n_items)
        sim.faults.__dict__.update(dict(drop_in=loss, drop_out=loss, duplicate=0.05, reorder=0.05))
        t = time.perf_counter()
        try:
            await conn.mission.upload(items)
            stored_ok = plans_equal(items, sim.mission, MissionType.MISSION, conn.autopilot)
            ok_up += stored_ok
            got = await conn.mission.download()
            ok_both += stored_ok and plans_equal(items, got, MissionType.MISSION, conn.autopilot)
        except MissionError as exc:
            print(f"  try {seed}: {exc}", file=sys.stderr)
        times.append(time.perf_counter() - t)
        await conn.close()
        await sim.stop()
    return ok_up, ok_both, tries, times


async def dead_link(timeout_s: float) -> float:
    sim, conn = await session(
        SimConfig(), TransferConfig(timeout_s=timeout_s, retries=5, verify_lost_ack=False)
    )
    sim.faults.go_silent(3600)
    t = time.perf_counter()
    try:
        await conn.mission.upload(mission(sim.home, 50))
    except MissionError:
        pass
    elapsed = time.perf_counter() - t
    await conn.close()
    await sim.stop()
    return elapsed


async def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tries", type=int, default=50)
    ap.add_argument("--loss", type=float, default=0.2)
    ap.add_argument("--items", type=int, default=50)
    ap.add_argument("--timeout", type=float, default=0.3, help="protocol timeout for the lossy tries (s)")
    ap.add_argument(
        "--skip-default-dead-link", action="store_true", help="skip the 9 s dead-link run at 1.5 s"
    )
    args = ap.parse_args()
    up, down = await clean_times(args.items)
    print(
        f"clean loopback, {args.items} items: upload {up * 1000:.1f} ms, download {down * 1000:.1f} ms (median of 5)"
    )
    ok_up, ok_both, n, times = await lossy_tries(args.tries, args.loss, args.items, args.timeout)
    print(
        f"{args.loss:.0%} loss each way (+5% dup, 5% reorder), timeout {args.timeout} s, 5 retries: "
        f"upload ok {ok_up}/{n}, upload+download ok {ok_both}/{n}; "
        f"median {statistics.median(times):.1f} s, max {max(times):.1f} s per try"
    )
    if not args.skip_default_dead_link:
        print(f"dead link -> TIMEOUT at 1.5 s x 6 tries: {await dead_link(1.5):.2f} s")
    print(f"dead link -> TIMEOUT at {args.timeout} s x 6 tries: {await dead_link(args.timeout):.2f} s")


if __name__ == "__main__":
    asyncio.run(main())
