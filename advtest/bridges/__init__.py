"""Bridges that let policies trained in other simulators drive advtest victims."""
