"""Streaming spring-fault monitor for mining vibrating screens."""
