"""Replay of recorded MCAP logs and a simulated plant."""
