"""The live monitor: Zenoh in, pipeline, Zenoh and MCAP out.

The Zenoh subscriber callback only copies the key, the payload and its encoding (JSON or
protobuf, from the sample's Zenoh encoding) into a bounded queue (counted when full); one worker
thread runs the pipeline, publishes features and alerts, records, answers status queries and
watches for silent sensors; a watchdog restarts it should it ever die. A failing recorder is an
alert (``recorder_failed`` on ``<prefix>/_monitor/alerts``), never a stop. Under sustained overload
the callback turns some screens' blocks away, so the others are analysed whole (:mod:`.overload`).
Stopping (``stop()``, SIGINT or SIGTERM) drains the queue for at most
``STOP_DRAIN_S``, counts what is left, then finishes the MCAP file.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import zenoh

from ..constants import AlertKind
from ..io.baseline_store import BaselineFiles
from ..io.contract import key
from ..io.codec import LEAVES, REJECTED
from ..io.recorder import record_fused, record_outputs
from ..io.rotating import RotatingRecorder
from ..pipeline.config import MonitorConfig
from ..pipeline.core import Pipeline
from ..pipeline.text import format_alert
from ..records import Alert, Features, Output
from .commission import answer_commission, answer_status, status_replies, summary_lines
from .failover import Failover
from .options import Counters, DaemonOptions
from .outlets import Outlets
from .sinks import Sink, call_sinks
from .subset import canonical_screens, once_each, share_chunks, share_note, worker_tag
from .supervise import MONITOR_ID, RecorderWatch, discard_backlog, log_stopped, watchdog, worker_error
from .alert_budget import AlertBudget
from .ingest import ByteQueue, Ingested, Item, check_limits, ingest, item_of
from .overload import Overload

__all__ = ["Monitor", "DaemonOptions", "Counters", "MONITOR_ID", "STOP_DRAIN_S"]

STOP_DRAIN_S = 3.0  # a stop processes the backlog for at most this long
BATCH_ITEMS = 1000  # queued payloads the worker takes at once (a backlog: each screen's blocks analysed together)

log = logging.getLogger("monitor.daemon")


class Monitor:
    """One monitor process: a Zenoh session feeding one :class:`Pipeline`."""

    def __init__(self, session: zenoh.Session, config: MonitorConfig | None = None,
                 options: DaemonOptions | None = None, on_alert: Callable[[Alert], None] | None = None,
                 sinks: Sequence[Sink] = ()):
        self.session, self.opts = session, check_limits(options or DaemonOptions())
        self.screens = canonical_screens(self.opts.screens)  # Zenoh routes only these screens' keys to us
        self.store = BaselineFiles(self.opts.state_dir) if self.opts.state_dir else None
        self.pipeline = Pipeline(config, baselines=self.store)
        self.cfg, self.counters = self.pipeline.cfg, Counters()
        self.recorder: RotatingRecorder | None = None
        if self.opts.record_dir:
            Path(self.opts.record_dir).mkdir(parents=True, exist_ok=True)  # fail now, not at the first block
            self.recorder = RotatingRecorder(self.opts.record_dir, self.opts.rotate_bytes, self.opts.rotate_s,
                                             tag=worker_tag(self.opts.worker), raw=self.opts.raw_ring())
        self.on_alert = on_alert or (lambda a: None)
        self.sinks: list[Sink] = list(sinks)  # views of the fleet (live/sinks.py); add before data flows
        self._queue = ByteQueue(self.opts.queue_size, self.opts.max_queue_bytes)
        self._lock, self._stop = threading.Lock(), threading.Event()
        self.outlets = Outlets(session)  # features and alerts publishers, by key
        self._last_arrival: dict[str, float] = {}
        self._last_summary = time.monotonic()
        self._budget = AlertBudget(self.opts.alerts_per_minute)
        self.overload = Overload(self.opts.shed, self.opts.evict_after_s, self.cfg.alerts.stale_after_s, self.opts.never_shed,
                                 self.pipeline.commissioning)
        p = self.opts.prefix
        chunks = once_each(share_chunks(self.screens, self.opts.worker), self._on_sample)  # --workers N: its part
        self._declared: list[Any] = [session.declare_subscriber(f"{p}/{c}/{leaf}", cb) for c, cb in chunks for leaf in LEAVES]
        self._declared += [session.declare_queryable(f"{p}/{self.screens}/status", lambda q: answer_status(self, q)),
                           session.declare_queryable(f"{p}/{self.screens}/commission", lambda q: answer_commission(self, q))]
        self.failover = Failover(session, p, self.screens, worker_tag(self.opts.worker)) if self.opts.failover else None
        self._recorder_watch = RecorderWatch(self.recorder) if self.recorder else None
        self._stop_by = float("inf")  # monotonic deadline of the stop's drain
        self._start_worker(restart=False)
        threading.Thread(target=watchdog, args=(self._stop, lambda: self._worker.is_alive(), self._start_worker),
                         name="monitor-watchdog", daemon=True).start()
        log.info("monitoring %s/%s/centroid and accel%s%s", p, self.screens, share_note(self.opts.worker),
                 f", recording to {self.opts.record_dir}" if self.recorder else "")

    @property
    def active(self) -> bool:
        """Publishing and answering: always, but a standby of a failover group (analysing silently)."""
        return self.failover is None or self.failover.active

    # --- zenoh threads: keep these tiny -----------------------------------
    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            k = str(sample.key_expr)
            if self.overload.admits(k):  # else shed
                self.overload.queued(k, (item := item_of(sample, k))[2])  # first: the worker may take it at once
                self._queue.put_ranked(item, lambda: self.overload.priority(k))
        except queue.Full:
            self.counters.dropped_queue_full += 1
            self.overload.lost(k, item[2])
        except Exception:  # noqa: BLE001 - zenoh would swallow it; count it instead
            self.counters.callback_errors += 1

    def status(self, screen_ids: Sequence[str] | None = None) -> list[dict[str, Any]]:
        """The status reply (README: Contract additions) of each screen in ``screen_ids`` seen (None: all, in
        order of first sight, shed ones last), each with the daemon's counters under ``monitor``; any thread."""
        return status_replies(self, screen_ids)

    def _to_sinks(self, method: str, *args: Any) -> None:
        if method == "close" or self.active:  # a standby shows nothing: its views would double the active one's
            self.counters.sink_errors += call_sinks(self.sinks, method, *args, failed=self.counters.sink_errors)

    # --- worker -------------------------------------------------------------
    def _start_worker(self, restart: bool = True) -> None:
        if restart:
            self.counters.worker_restarts += 1
            log.error("the worker thread died; restarting it (restart %d)", self.counters.worker_restarts)
        self._worker = threading.Thread(target=self._run, name="monitor-worker", daemon=True)
        self._worker.start()

    def _run(self) -> None:
        next_tick = time.monotonic() + 1.0
        while not (self._stop.is_set() and (self._queue.empty() or time.monotonic() > self._stop_by)):
            self.counters.worker_last_run = time.time()
            items = self._queue.take(BATCH_ITEMS, timeout=0.2)
            try:
                if items:
                    self._handle(items)
                now = time.monotonic()
                if now >= next_tick:
                    next_tick = now + 1.0
                    self._tick(now)
                if self._recorder_watch is not None:
                    self._emit(self._recorder_watch.check())
            except Exception:  # noqa: BLE001 - whatever it is, log it, keep serving
                worker_error(self.counters)
            finally:
                self._queue.done(items)

    def _handle(self, items: Sequence[Item]) -> None:
        start, items = time.perf_counter(), self.overload.still_kept(items)
        self.counters.received += len(items)
        self.counters.largest_batch = max(self.counters.largest_batch, len(items))
        excused = self.overload.excused(items)
        with self._lock:
            gots = ingest(self.pipeline, self.opts.prefix, [(k, p, e) for k, p, _, e in items], self.opts.max_ahead_s,
                          excused)
        for (k, payload, arrival, encoding), got in zip(items, gots):
            try:  # one block's bug loses that block's outputs, never the rest of the batch's
                self._handled(k, payload, arrival, encoding, got)
            except Exception:  # noqa: BLE001
                worker_error(self.counters)
        self.overload.worked(len(items), time.perf_counter() - start,
                             {g.block.screen_id: g.block.fs / g.block.n for g in gots if g.block is not None})

    def _handled(self, k: str, payload: bytes, arrival: float, encoding: str, got: Ingested) -> None:
        """Record, show and publish what became of one payload."""
        if self.recorder and (b := got.behind) is not None:  # replay feeds these to its sequencer too
            self.recorder.write(k.rsplit("/", 1)[0] + "/" + REJECTED[got.leaf], b.t0, payload, b.seq, encoding)
        if got.block is None or got.screen_id is None:
            return
        self.counters.accepted += 1
        self._last_arrival[got.screen_id] = arrival
        try:
            if self.recorder:  # the recorder fits seq into MCAP's uint32 sequence field
                self.recorder.write(k, got.block.t0, payload, sequence=got.block.seq, encoding=encoding)
                if got.analysed is not None and got.analysed is not got.block:
                    record_fused(self.recorder, self.opts.prefix, got.analysed)
        finally:  # outputs are published whatever the recorder does
            if got.analysed is not None:
                self._to_sinks("on_block", k, got.analysed, payload)
            self._emit(got.outputs)

    def _emit(self, outputs: Sequence[Output]) -> None:
        self.overload.noted(outputs)
        for o in outputs:
            if isinstance(o, Alert) and not self._budget.allow(o):
                continue  # chatter: recorded and counted, not published
            if not self.active and o.screen_id != MONITOR_ID:
                continue  # a standby: analysed and recorded, the budget kept as the active's, not published
            leaf = "features" if isinstance(o, Features) else "alerts"
            self._publish(key(self.opts.prefix, o.screen_id, leaf), json.dumps(o.to_dict()).encode())
            if isinstance(o, Alert):
                log.log(logging.DEBUG if o.kind == AlertKind.NOT_MONITORED else logging.WARNING if o.active else
                        logging.INFO, "ALERT %s", format_alert(o))  # the overload line names how many are shed
                self.on_alert(o)
        if self.recorder:  # after publishing: what the recorder does cannot hold back an alert
            record_outputs(self.recorder, self.opts.prefix, outputs)
        if outputs:
            self._to_sinks("on_outputs", outputs)

    def _publish(self, topic: str, body: bytes) -> None:
        self.outlets.put(topic, body)
        self.counters.published[topic.rsplit("/", 1)[-1]] += 1

    def _tick(self, now: float) -> None:
        stale_after, backlog = self.cfg.alerts.stale_after_s, self._queue.backlog_s()
        backlogged = backlog > stale_after / 2  # then arrival times say nothing
        self._emit(self.overload.tick(now, backlog, self.counters.dropped_queue_full, self.pipeline.screen_ids, self._last_arrival))
        for sid, last in list(self._last_arrival.items()):
            if self.overload.is_shed(sid):
                continue  # its blocks come, turned away: neither stale nor forgotten
            if now - last >= self.opts.evict_after_s:  # forgotten: frees the slot for a new screen
                with self._lock:
                    self.pipeline.evict(sid)
                del self._last_arrival[sid]
                self._budget.forget(sid)
                self.outlets.drop(self.opts.prefix, sid)
            elif now - last >= stale_after and not backlogged:
                with self._lock:
                    alerts = self.pipeline.mark_stale(sid)
                self._emit(alerts)
        if now - self._last_summary >= self.opts.summary_every_s:
            self._last_summary = now
            for line in self.summary_lines():
                log.info("%s", line)

    def summary_lines(self) -> list[str]:
        return summary_lines(self)

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until the queue is empty and the last item processed (tests, demo)."""
        return self._queue.wait_done(timeout)

    def stop(self, drain_s: float = STOP_DRAIN_S) -> None:
        """Undeclare, drain what was received (for at most ``drain_s``), then finish the recording."""
        if self._stop.is_set():
            return
        for handle in self._declared:  # subscribers and queryables
            handle.undeclare()
        self._stop_by = time.monotonic() + drain_s
        self._stop.set()
        self._worker.join(timeout=drain_s + 1.0)
        self.counters.dropped_at_stop += discard_backlog(self._queue)  # counted, never silently lost
        if self.failover is not None:  # after the drain's outputs: the standby takes over from here
            self.failover.close()
        if self.recorder:  # even if the worker is stuck: after this nothing is written, no file opened
            self.recorder.close()
        self.outlets.close()
        self._to_sinks("close")
        log_stopped(self.counters, self.pipeline.rejected, drain_s)
