"""advtest: scenario-based adversarial safety testing for automated-parking RL policies."""

__version__ = "0.1.0"
