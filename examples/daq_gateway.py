"""An example gateway: a capture of accelerometer channels (CSV or WAV) published as AccelBlocks.

A data acquisition unit on a screen samples the triaxial accelerometers together;
this script stands in for its gateway. It reads a capture, cuts it into blocks of
``--block`` samples and publishes each on ``<prefix>/<screen>/accel`` at the pace
of its own sample times (``--speed 0``: as fast as possible), as the contract's
AccelBlock (``../shared/contract.md``). A real gateway does the same with the
unit's driver in place of the file.

- ``--layout``: which sensors, and where (the layout TOML of ``monitor simulate
  --accel``: ``[[sensor]]`` with ``name`` and ``position``; other keys are ignored).
- CSV: a header row, then one row per sample; a column ``<name>.ax``, ``.ay`` and
  ``.az`` per sensor, in m/s² (other columns, e.g. time, are ignored). ``--fs``
  gives the rate.
- WAV: 3 channels per sensor in layout order (ax, ay, az); ``--scale`` m/s² per
  full scale; the rate is the file's.

Run ``python examples/daq_gateway.py --help``; e.g.::

    python examples/daq_gateway.py capture.csv --layout layout.toml --fs 1000 --screen s7 \\
        --connect tcp/127.0.0.1:7447
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
import wave
from pathlib import Path

import numpy as np

from monitor.errors import MonitorError
from monitor.io.accel_codec import encode_accel_block
from monitor.io.contract import key
from monitor.live.publisher import PacedPublisher
from monitor.live.transport import open_session, zenoh_config
from monitor.physics.accelerometers import parse_layout
from monitor.records import AccelBlock


def read_csv(path: Path, names: list[str]) -> np.ndarray:
    """(N, 3, n) m/s² from the columns ``<name>.ax|ay|az``."""
    with path.open(newline="", encoding="utf-8") as f:
        rows = csv.reader(f)
        header = next(rows)
        cols = []
        for name in names:
            for ax in ("ax", "ay", "az"):
                if f"{name}.{ax}" not in header:
                    raise MonitorError(f"{path}: no column {name}.{ax}")
                cols.append(header.index(f"{name}.{ax}"))
        try:
            data = np.array([[float(r[c]) for c in cols] for r in rows if r])
        except (ValueError, IndexError) as exc:
            raise MonitorError(f"{path}: not a number in a sensor column ({exc})") from None
    return data.T.reshape(len(names), 3, -1)


def read_wav(path: Path, n_sensors: int, scale: float) -> tuple[np.ndarray, float]:
    """(N, 3, n) m/s² and the rate of a PCM WAV with 3 channels per sensor."""
    with wave.open(str(path)) as w:
        if w.getnchannels() != 3 * n_sensors:
            raise MonitorError(f"{path}: {w.getnchannels()} channels, the layout needs {3 * n_sensors}")
        width = w.getsampwidth()
        if width not in (2, 4):
            raise MonitorError(f"{path}: {8 * width}-bit samples; 16 or 32-bit PCM only")
        raw = np.frombuffer(w.readframes(w.getnframes()), dtype=np.int16 if width == 2 else np.int32)
        full = float(2 ** (8 * width - 1))
        return (raw.reshape(-1, 3 * n_sensors).T / full * scale).reshape(n_sensors, 3, -1), float(w.getframerate())


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("capture", type=Path, help="CSV or WAV file of the accelerometer channels")
    p.add_argument("--layout", type=Path, required=True, help="sensor names and positions (layout TOML)")
    p.add_argument("--screen", default="s1", help="screen id (default s1)")
    p.add_argument("--fs", type=float, help="CSV: sampling rate, Hz")
    p.add_argument("--scale", type=float, default=1.0, help="WAV: m/s² at full scale (default 1)")
    p.add_argument("--block", type=int, default=100, help="samples per AccelBlock (default 100)")
    p.add_argument("--speed", type=float, default=1.0, help="x real time (0: as fast as possible)")
    p.add_argument("--prefix", default="screens")
    p.add_argument("--connect", action="append", default=[], help="Zenoh endpoint of the monitor or a router")
    args = p.parse_args()
    if not 1 <= args.block <= 10_000:
        p.error("--block must be 1..10000 samples (the contract's limit)")
    try:
        layout = parse_layout(args.layout.read_text(encoding="utf-8"), str(args.layout))
        names = [s.name for s in layout.sensors]
        positions = np.array([s.position for s in layout.sensors])
        if args.capture.suffix.lower() == ".wav":
            data, fs = read_wav(args.capture, len(names), args.scale)
        elif args.fs:
            data, fs = read_csv(args.capture, names), args.fs
        else:
            raise MonitorError("a CSV capture needs --fs")
        topic, t0 = key(args.prefix, args.screen, "accel"), round(time.time(), 3)
        with open_session(zenoh_config(connect=args.connect)) as session, PacedPublisher(session, args.speed) as out:
            for seq, i in enumerate(range(0, data.shape[2], args.block)):
                chunk = data[:, :, i:i + args.block]
                b = AccelBlock(args.screen, seq, t0 + i / fs, fs, tuple(names), positions, chunk)
                out.put(topic, b.t_end, encode_accel_block(b))
            print(f"published {out.delivery.describe()} on {topic}", file=sys.stderr)
    except (MonitorError, OSError, wave.Error, EOFError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
