"""The mission transfer protocol, one client for mission, fence and rally.

Follows the MAVLink mission protocol: a timeout per step (1.5 s by default),
5 retries of a step before `TIMEOUT`, item requests answered in whatever
order and as often as they come (MISSION_REQUEST_INT and legacy
MISSION_REQUEST alike), MISSION_ACK errors mapped to `MissionResult`.

On a lossy link that is still alive, the retries need not be the end: with
`TransferConfig.patience_s` a step that ran out of retries goes on asking
while the autopilot's heartbeat still comes (`MissionClient.alive`), for up
to that long without an answer. The service uses it, so that 20 % loss slows
a fence download down instead of failing it and reconnecting the link.

Two ArduPilot habits shape it:

- A repeated item is answered with MAV_MISSION_INVALID_SEQUENCE and the
  vehicle carries on, so such an ack during an upload is not the end. It
  means the vehicle holds that item and waits for the next one, whose
  request was lost: the client sends the next item at once (ArduPilot takes
  the item it expects whether asked or not, and asks again for it only
  after a second or more; MissionItemProtocol::update).
- The final MISSION_ACK can be lost. The client then sends the last item
  again: PX4 answers a repeat of the last item of a finished upload with
  ACCEPTED once more; ArduPilot answers an item after its transfer has
  ended with MAV_MISSION_ERROR. An ERROR then, or no answer at all, is
  settled by downloading the plan and comparing it with what was sent:
  equal is success, anything else is `TIMEOUT`.

Two PX4 habits, too:

- It repeats MISSION_COUNT (about each 250 ms of its time) until the first
  item is asked for. A repeated count answers a lost item request: the
  request is sent again at once, not after the step timeout, which the
  repeats would otherwise keep from running out.
- Once its side of a download has ended (its 5 s protocol timeout, a
  restart), PX4 ignores item requests without a word. A download item that
  runs out of retries therefore starts the download again from
  MISSION_REQUEST_LIST (asking again, in order, for the items it has, to
  compare them), while patience lasts.

A transfer is cancellable: cancelling the awaiting task sends
MISSION_ACK(OPERATION_CANCELLED) to the vehicle and leaves no task behind.
Any other failure (a timeout, a refusal, a spoofed message detected) sends
the same cancel, so no transfer is ever left open on the vehicle (an open
one makes ArduPilot deny the next upload).

Only messages that belong to the transfer in progress count:

- from the autopilot's system and component, addressed to our system (a
  broadcast target does not count) and of the transfer's mission_type;
- upload: a MISSION_REQUEST for a seq of this plan (answered in any order),
  a final ACCEPTED only once every item was requested (an ACCEPTED after a
  skip ahead to the last item is not the end);
- download: the item for the seq just requested; a second MISSION_COUNT
  with a different count fails the download (someone else answers for the
  vehicle), as does a count past the protocol's 0..65535.

An impostor that copies the autopilot's ids can still race it (only MAVLink
signing stops that); such a transfer fails cleanly or is caught by the
read-back of `companion.transfer.verified`, never taken as is.
"""

from __future__ import annotations

import asyncio
import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import Enum, IntEnum

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink import extensions
from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import MissionItem, renumber
from companion.mavlink.link import Link, Message, addressed_to, from_system
from companion.transfer.compare import plans_equal

Progress = Callable[[int, int], None]


class MissionType(IntEnum):
    MISSION = mavlink.MAV_MISSION_TYPE_MISSION
    FENCE = mavlink.MAV_MISSION_TYPE_FENCE
    RALLY = mavlink.MAV_MISSION_TYPE_RALLY


class MissionResult(Enum):
    SUCCESS = "success"
    ERROR = "error"
    UNSUPPORTED_FRAME = "unsupported_frame"
    UNSUPPORTED = "unsupported"
    NO_SPACE = "no_space"
    INVALID = "invalid"
    INVALID_PARAM = "invalid_param"
    INVALID_SEQUENCE = "invalid_sequence"
    DENIED = "denied"
    CANCELLED = "cancelled"  # the vehicle cancelled the transfer
    TIMEOUT = "timeout"
    BUSY = "busy"  # another transfer of ours runs on this link


_ACK_RESULTS = {
    mavlink.MAV_MISSION_ACCEPTED: MissionResult.SUCCESS,
    mavlink.MAV_MISSION_ERROR: MissionResult.ERROR,
    mavlink.MAV_MISSION_UNSUPPORTED_FRAME: MissionResult.UNSUPPORTED_FRAME,
    mavlink.MAV_MISSION_UNSUPPORTED: MissionResult.UNSUPPORTED,
    mavlink.MAV_MISSION_NO_SPACE: MissionResult.NO_SPACE,
    mavlink.MAV_MISSION_INVALID: MissionResult.INVALID,
    mavlink.MAV_MISSION_INVALID_SEQUENCE: MissionResult.INVALID_SEQUENCE,
    mavlink.MAV_MISSION_DENIED: MissionResult.DENIED,
    mavlink.MAV_MISSION_OPERATION_CANCELLED: MissionResult.CANCELLED,
}


def result_of_ack(code: int) -> MissionResult:
    """MAV_MISSION_RESULT -> MissionResult (INVALID_PARAM1..7 all map to INVALID_PARAM)."""
    if mavlink.MAV_MISSION_INVALID_PARAM1 <= code <= mavlink.MAV_MISSION_INVALID_PARAM7:
        return MissionResult.INVALID_PARAM
    return _ACK_RESULTS.get(code, MissionResult.ERROR)


class MissionError(LinkError):
    """A mission, fence or rally transfer that did not succeed; `.result` says why."""

    def __init__(
        self, result: MissionResult, detail: str = "", mission_type: MissionType | None = None
    ) -> None:
        self.mission_type = mission_type
        prefix = f"{mission_type.name.lower()} " if mission_type is not None else ""
        super().__init__(result, prefix + detail)


class _Stalled(Exception):
    """A download step whose retries ran out: the download starts again while patience lasts."""


@dataclass(frozen=True)
class TransferConfig:
    """The spec's defaults: 1.5 s per step, 5 retries."""

    timeout_s: float = 1.5
    retries: int = 5
    patience_s: float = 0.0  # after the retries, ask on this long while the heartbeat comes (0: no)
    verify_lost_ack: bool = True  # download and compare when the final ack never comes


@dataclass(frozen=True)
class Download:
    items: list[MissionItem]
    opaque_id: int  # the vehicle's id of this plan; 0 when it gives none


class MissionClient:
    """Mission, fence and rally transfers with one autopilot."""

    def __init__(
        self,
        link: Link,
        autopilot: Autopilot,
        config: TransferConfig = TransferConfig(),
        alive: Callable[[], bool] = lambda: False,
    ) -> None:
        self.link = link
        self.autopilot = autopilot
        self.config = config
        self.alive = alive  # the autopilot's heartbeat still comes (`Heartbeat.alive`)
        self._lock = asyncio.Lock()
        self._from_vehicle = from_system(autopilot.system_id, autopilot.component_id)
        self._to_us = addressed_to(link)
        self.ignored = 0  # messages of a transfer's types that did not belong to it (spoofed, stale)
        self.sent_unasked = 0  # upload items sent on INVALID_SEQUENCE, before the vehicle asked again
        self._ardupilot = autopilot.flavour is Flavour.ARDUPILOT

    # ---- helpers ----

    def _subscribe(self, mission_type: MissionType, *types: str):
        def match(msg: Message) -> bool:
            ok = (
                self._from_vehicle(msg)
                and self._to_us(msg)
                and getattr(msg, "target_system", 0) == self.link.system_id
                and int(getattr(msg, "mission_type", 0)) == int(mission_type)
            )
            if not ok:
                self.ignored += 1
            return ok

        return self.link.subscribe(*types, predicate=match)

    def _gives_up(self, tries: int, silent_since: float) -> bool:
        """After a timeout: the retries are spent and, past them, patience too (or the link is dead)."""
        if tries <= self.config.retries:
            return False
        patient = self.config.patience_s > 0 and self.alive()
        return not (patient and time.monotonic() - silent_since < self.config.patience_s)

    @property
    def _target(self) -> tuple[int, int]:
        return self.autopilot.system_id, self.autopilot.component_id

    def _cancel(self, mission_type: MissionType) -> None:
        self.link.send(
            self.link.mav.mission_ack_encode(
                *self._target, mavlink.MAV_MISSION_OPERATION_CANCELLED, int(mission_type)
            )
        )

    # ---- download ----

    async def download(
        self, mission_type: MissionType = MissionType.MISSION, progress: Progress | None = None
    ) -> list[MissionItem]:
        """The vehicle's plan of this type, items numbered 0..n-1 (ArduPilot's mission: seq 0 is home)."""
        return (await self.download_with_id(mission_type, progress)).items

    async def download_with_id(
        self,
        mission_type: MissionType = MissionType.MISSION,
        progress: Progress | None = None,
        known: Download | None = None,
    ) -> Download:
        """The plan with the vehicle's id of it; `known` when the vehicle names the same one (see `_download`)."""
        async with self._lock:
            return await self._guarded(mission_type, self._download(mission_type, progress, known))

    async def _guarded(self, mission_type: MissionType, coro):
        try:
            return await coro
        except asyncio.CancelledError:
            self._cancel(mission_type)
            raise
        except MissionError as exc:
            if exc.result is not MissionResult.CANCELLED:  # the vehicle's own cancel closed it already
                self._cancel(mission_type)
            raise

    async def _download(
        self, mission_type: MissionType, progress: Progress | None, known: Download | None = None
    ) -> Download:
        """The plan, item by item; a stalled item restarts the download from MISSION_REQUEST_LIST while
        patience lasts (PX4 silently ignores item requests once its side of the transfer has ended).

        With `known` (a plan downloaded before) and a vehicle that names its plans (a nonzero opaque
        id), a MISSION_COUNT with the same count and id ends the download at once: `known` is returned."""
        mt = int(mission_type)
        with self._subscribe(
            mission_type, "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"
        ) as sub:
            items: dict[int, MissionItem] = {}
            stalled_since, stalled_at = 0.0, -1  # patience counts from the first stall at this many items
            while True:
                count, opaque_id = await self._count(sub, mission_type)
                if (
                    known is not None
                    and opaque_id
                    and (count, opaque_id)
                    == (
                        len(known.items),
                        known.opaque_id,
                    )
                ):
                    self._ack(mission_type)
                    return known
                try:
                    await self._items(sub, mission_type, count, items, progress)
                    break
                except _Stalled as stall:
                    if len(items) > stalled_at:
                        stalled_since, stalled_at = time.monotonic(), len(items)
                    if self._gives_up(self.config.retries + 1, stalled_since):
                        raise MissionError(MissionResult.TIMEOUT, str(stall), mission_type) from None
            self._ack(mission_type)
        return Download([replace(items[i], mission_type=mt) for i in range(count)], opaque_id)

    def _ack(self, mission_type: MissionType) -> None:
        self.link.send(
            self.link.mav.mission_ack_encode(*self._target, mavlink.MAV_MISSION_ACCEPTED, int(mission_type))
        )

    async def _count(self, sub, mission_type: MissionType) -> tuple[int, int]:
        """MISSION_REQUEST_LIST until a MISSION_COUNT comes: (count, opaque id or 0)."""
        request_list = self.link.mav.mission_request_list_encode(*self._target, int(mission_type))
        self.link.send(request_list)
        count_msg = await self._await(
            sub,
            mission_type,
            ("MISSION_COUNT",),
            lambda: self.link.send(request_list),
            "no MISSION_COUNT",
            stray=(
                mavlink.MAV_MISSION_ERROR,
            ),  # ArduPilot's late answer to our repeat of an upload's last item
        )
        count = int(count_msg.count)
        if not 0 <= count <= 65535:
            raise MissionError(MissionResult.INVALID, f"MISSION_COUNT {count} is out of range", mission_type)
        return count, extensions.read(count_msg, extensions.COUNT_OPAQUE_ID)

    async def _items(
        self,
        sub,
        mission_type: MissionType,
        count: int,
        items: dict[int, MissionItem],
        progress: Progress | None,
    ) -> None:
        """Items 0..count-1 requested in order into `items` (those already there are asked for again, to
        be compared: PX4 answers requests only in order from 0); `_Stalled` once an item's retries run out."""
        mt = int(mission_type)
        for seq in range(count):
            request = self.link.mav.mission_request_int_encode(*self._target, seq, mt)
            self.link.send(request)
            while True:
                msg = await self._await(
                    sub,
                    mission_type,
                    ("MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_COUNT"),
                    functools.partial(self.link.send, request),
                    f"no item {seq} of {count}",
                    patient=False,
                )
                if msg.get_type() == "MISSION_COUNT":
                    if int(msg.count) != count:
                        raise MissionError(
                            MissionResult.INVALID,
                            f"two MISSION_COUNTs ({count} and {int(msg.count)}) in one download: "
                            "another system answers for the vehicle",
                            mission_type,
                        )
                    # a repeat of the count: our list request was resent, or (PX4, which repeats
                    # its count until the first item is asked for) our item request was lost
                    self.link.send(request)
                    continue
                got, item = int(msg.seq), MissionItem.from_msg(msg)
                if got in items and not items[got].same_as(item):
                    raise MissionError(
                        MissionResult.INVALID,
                        f"two different items {got} in one download: another system answers for the vehicle",
                        mission_type,
                    )
                if got == seq:
                    items[seq] = item
                    break
                self.ignored += 1  # not the item requested: a late repeat, or not the vehicle's
            if progress is not None:
                progress(seq + 1, count)

    async def _await(
        self,
        sub,
        mission_type: MissionType,
        wanted: tuple[str, ...],
        resend: Callable[[], None],
        what: str,
        patient: bool = True,
        stray: tuple[int, ...] = (),
    ) -> Message:
        """The next message of a wanted type, resending on timeout; vehicle NACKs raise, but for those
        `stray` (an earlier transfer's late answers). Not `patient`: `_Stalled` once the retries are
        spent (the caller decides what patience means)."""
        tries, since = 0, time.monotonic()
        while True:
            try:
                msg = await sub.get(self.config.timeout_s)
            except TimeoutError:
                tries += 1
                if not patient and tries > self.config.retries:
                    raise _Stalled(f"{what} after {tries} tries") from None
                if self._gives_up(tries, since):
                    raise MissionError(
                        MissionResult.TIMEOUT, f"{what} after {tries} tries", mission_type
                    ) from None
                resend()
                continue
            if msg.get_type() in wanted:
                return msg
            if msg.get_type() == "MISSION_ACK" and msg.type in stray:
                self.ignored += 1
                continue
            if msg.get_type() == "MISSION_ACK" and msg.type not in (
                mavlink.MAV_MISSION_ACCEPTED,
                mavlink.MAV_MISSION_INVALID_SEQUENCE,
            ):
                # INVALID_SEQUENCE is ArduPilot's answer to a repeated item: a late echo, never the end
                raise MissionError(result_of_ack(msg.type), "refused by the vehicle", mission_type)

    # ---- upload ----

    async def upload(
        self,
        items: list[MissionItem],
        mission_type: MissionType = MissionType.MISSION,
        progress: Progress | None = None,
    ) -> int:
        """Replace the vehicle's plan of this type; returns the vehicle's opaque id of it (0 if none).

        Items are renumbered 0..n-1 and given this mission type. For an
        ArduPilot mission, seq 0 is home.
        """
        mt = int(mission_type)
        plan = [replace(item, mission_type=mt) for item in renumber(list(items))]
        async with self._lock:
            return await self._guarded(mission_type, self._upload(plan, mission_type, progress))

    async def _upload(
        self, plan: list[MissionItem], mission_type: MissionType, progress: Progress | None
    ) -> int:
        cfg = self.config
        mt = int(mission_type)
        n = len(plan)
        count_msg = self.link.mav.mission_count_encode(*self._target, n, mt)
        with self._subscribe(mission_type, "MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK") as sub:
            self.link.send(count_msg)
            last_sent: Message = count_msg
            highest = -1
            requested: set[int] = set()  # the upload is complete only once every item was asked for
            unasked: set[int] = set()  # or sent on INVALID_SEQUENCE (ArduPilot): its ACCEPTED then counts
            tries, since = 0, time.monotonic()
            saw_invalid_sequence = False
            while True:
                try:
                    msg = await sub.get(cfg.timeout_s)
                except TimeoutError:
                    tries += 1
                    if len(requested | unasked) == n:  # only the final ack is awaited: the last item again
                        # draws it (PX4 acks a repeat of the last item; ArduPilot answers ERROR, below)
                        if tries <= cfg.retries:
                            self.link.send(last_sent)
                            continue
                        if cfg.verify_lost_ack:
                            return await self._verify(plan, mission_type)
                    elif tries <= cfg.retries or not self._gives_up(tries, since):
                        self.link.send(last_sent)
                        continue
                    echoes = (
                        " (the vehicle answered repeats with INVALID_SEQUENCE)"
                        if saw_invalid_sequence
                        else ""
                    )
                    raise MissionError(
                        MissionResult.TIMEOUT,
                        f"upload stalled after item {highest} of {n}{echoes}",
                        mission_type,
                    ) from None
                kind = msg.get_type()
                if kind in ("MISSION_REQUEST", "MISSION_REQUEST_INT"):
                    seq = int(msg.seq)
                    if not 0 <= seq < n:
                        self.ignored += 1
                        continue
                    last_sent = plan[seq].to_msg(*self._target)
                    self.link.send(last_sent)
                    if seq not in requested:
                        requested.add(seq)
                        highest, tries, since = max(highest, seq), 0, time.monotonic()
                        if progress is not None:
                            progress(seq + 1, n)
                    continue
                # MISSION_ACK
                code = int(msg.type)
                if code == mavlink.MAV_MISSION_ACCEPTED:
                    if len(requested | unasked) == n:
                        return extensions.read(msg, extensions.ACK_OPAQUE_ID)
                    continue  # a late ack of an earlier transfer
                if code == mavlink.MAV_MISSION_INVALID_SEQUENCE:
                    saw_invalid_sequence = True  # ArduPilot's answer to a repeated item: it carries on
                    if self._ardupilot and 0 <= highest < n - 1 and highest + 1 not in requested:
                        # it holds the item repeated and waits for the next, whose request was lost:
                        # send that now rather than wait a second or more for its own re-request
                        last_sent = plan[highest + 1].to_msg(*self._target)
                        self.link.send(last_sent)
                        unasked.add(highest + 1)
                        self.sent_unasked += 1
                    continue
                if (
                    code == mavlink.MAV_MISSION_ERROR
                    and len(requested | unasked) == n
                    and cfg.verify_lost_ack
                ):
                    # ArduPilot's answer to an item after its transfer ended (a duplicate of the last
                    # one after a lost final ack) as much as to a failure: the read-back decides
                    return await self._verify(plan, mission_type, "an ERROR ack after the last item")
                raise MissionError(result_of_ack(code), "refused by the vehicle", mission_type)

    async def _verify(
        self, plan: list[MissionItem], mission_type: MissionType, why: str = "final ack lost"
    ) -> int:
        """After a lost (or ambiguous) final ack: the upload succeeded iff the vehicle now holds the plan."""
        try:
            got = await self._download(mission_type, None)
        except MissionError:
            raise MissionError(MissionResult.TIMEOUT, f"{why} and read-back failed", mission_type) from None
        if plans_equal(plan, got.items, mission_type, self.autopilot):
            return got.opaque_id
        raise MissionError(MissionResult.TIMEOUT, f"{why} and the vehicle holds another plan", mission_type)

    # ---- clear ----

    async def clear(self, mission_type: MissionType = MissionType.MISSION) -> None:
        """Remove the vehicle's plan of this type (ArduPilot keeps home at mission seq 0)."""
        mt = int(mission_type)
        async with self._lock:
            with self._subscribe(mission_type, "MISSION_ACK") as sub:
                clear = self.link.mav.mission_clear_all_encode(*self._target, mt)
                self.link.send(clear)
                ack = await self._await(
                    sub,
                    mission_type,
                    ("MISSION_ACK",),
                    lambda: self.link.send(clear),
                    "no MISSION_ACK to MISSION_CLEAR_ALL",
                )
                assert ack.type == mavlink.MAV_MISSION_ACCEPTED
