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

import csv
import sys
import time
import wave
from pathlib import Path

import numpy as np

from monitor.apps.argtypes import Parser, integer, key_segment, number, path, screen_id
from monitor.errors import MonitorError
from monitor.user_files import check_regular_file, read_user_text
from monitor.io.accel_codec import encode_accel_block
from monitor.io.contract import FS_RANGE, MAX_SAMPLES, key
from monitor.live.publisher import PacedPublisher
from monitor.live.transport import open_session, zenoh_config
from monitor.physics.accelerometers import parse_layout
from monitor.records import AccelBlock


def read_csv(path: Path, names: list[str]) -> np.ndarray:
    """(N, 3, n) m/s² from the columns ``<name>.ax|ay|az``."""
    rows = csv.reader(read_user_text(path, str(path)).splitlines())
    header = next(rows, None)
    if header is None:
        raise MonitorError(f"{path}: empty (no header row)")
    cols = []
    for name in names:
        for ax in ("ax", "ay", "az"):
            if f"{name}.{ax}" not in header:
                raise MonitorError(f"{path}: no column {name}.{ax}")
            cols.append(header.index(f"{name}.{ax}"))
    try:
        data = np.array([[float(r[c]) for c in cols] for r in rows if r]).reshape(-1, len(cols))
    except (ValueError, IndexError) as exc:
        raise MonitorError(f"{path}: not a number in a sensor column ({exc})") from None
    if not np.isfinite(data).all():
        raise MonitorError(f"{path}: a sensor column holds nan or inf (the contract's samples are finite)")
    return data.T.reshape(len(names), 3, -1)


def read_wav(path: Path, n_sensors: int, scale: float) -> tuple[np.ndarray, float]:
    """(N, 3, n) m/s² and the rate of a PCM WAV with 3 channels per sensor."""
    try:
        w = wave.open(str(check_regular_file(path, str(path))))
    except (wave.Error, EOFError) as exc:
        raise MonitorError(f"{path}: not a PCM WAV file ({str(exc) or 'no header'})") from None
    with w:
        if w.getnchannels() != 3 * n_sensors:
            raise MonitorError(f"{path}: {w.getnchannels()} channels, the layout needs {3 * n_sensors}")
        width = w.getsampwidth()
        if width not in (2, 4):
            raise MonitorError(f"{path}: {8 * width}-bit samples; 16 or 32-bit PCM only")
        if not FS_RANGE[0] <= w.getframerate() <= FS_RANGE[1]:
            raise MonitorError(f"{path}: {w.getframerate()} Hz; the contract takes {FS_RANGE[0]:g} to {FS_RANGE[1]:g}")
        frames = w.readframes(w.getnframes())
        frame = 3 * n_sensors * width
        whole = frames[: len(frames) - len(frames) % frame]  # a file cut short: its last frame dropped
        raw = np.frombuffer(whole, dtype=np.int16 if width == 2 else np.int32).astype(float)
        full = float(2 ** (8 * width - 1))
        return (raw.reshape(-1, 3 * n_sensors).T / full * scale).reshape(n_sensors, 3, -1), float(w.getframerate())


def parser() -> Parser:
    """The command line; each bad value is argparse's one-line error naming the option, exit 2."""
    p = Parser(prog="daq_gateway.py", description=__doc__.split("\n\n")[0])
    p.add_argument("capture", type=lambda t: Path(path(t)), help="CSV or WAV file of the accelerometer channels")
    p.add_argument("--layout", type=lambda t: Path(path(t)), required=True, help="sensor names and positions (layout TOML)")
    p.add_argument("--screen", default="s1", type=screen_id, help="screen id (default s1)")
    p.add_argument("--fs", type=number(*FS_RANGE), help="CSV: sampling rate, Hz")
    p.add_argument("--scale", type=number(lo=0, lo_open=True, hi=1e6), default=1.0,
                   help="WAV: m/s² at full scale (default 1)")
    p.add_argument("--block", type=integer(1, MAX_SAMPLES), default=100, help="samples per AccelBlock (default 100)")
    p.add_argument("--speed", type=number(lo=0), default=1.0, help="x real time (0: as fast as possible)")
    p.add_argument("--prefix", default="screens", type=key_segment)
    p.add_argument("--connect", action="append", default=[], help="Zenoh endpoint of the monitor or a router")
    return p


def main() -> int:
    args = parser().parse_args()
    try:
        layout = parse_layout(read_user_text(args.layout, f"--layout {args.layout}"), str(args.layout))
        names = [s.name for s in layout.sensors]
        positions = np.array([s.position for s in layout.sensors])
        if args.capture.suffix.lower() == ".wav":
            data, fs = read_wav(args.capture, len(names), args.scale)
        elif args.fs:
            data, fs = read_csv(args.capture, names), args.fs
        else:
            raise MonitorError("a CSV capture needs --fs")
        if data.shape[2] == 0:
            raise MonitorError(f"{args.capture}: no samples")
        topic, t0 = key(args.prefix, args.screen, "accel"), round(time.time(), 3)
        with open_session(zenoh_config(connect=args.connect)) as session, PacedPublisher(session, args.speed) as out:
            for seq, i in enumerate(range(0, data.shape[2], args.block)):
                chunk = data[:, :, i:i + args.block]
                b = AccelBlock(args.screen, seq, t0 + i / fs, fs, tuple(names), positions, chunk)
                out.put(topic, b.t_end, encode_accel_block(b))
            print(f"published {out.delivery.describe()} on {topic}", file=sys.stderr)
    except (MonitorError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
