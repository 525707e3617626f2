"""Offline replay of MCAP recordings and alert-threshold tuning."""
