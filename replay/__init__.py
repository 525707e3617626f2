"""Offline replay of MCAP recordings and alert-threshold tuning (on top of :mod:`monitor`)."""

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """``python -m replay``."""
    from .cli import main as cli_main

    return cli_main(argv)
