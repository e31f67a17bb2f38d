"""Policies: loading (SB3 zips + manifest), the predict protocol, scripted and random agents."""
