"""Test-suite settings: Hypothesis runs derandomized so CI is reproducible run to run."""

from hypothesis import HealthCheck, settings

settings.register_profile(
    "advtest",
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("advtest")
