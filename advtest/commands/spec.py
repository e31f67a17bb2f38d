"""``advtest spec ROLE [--json]``: print the policy contract (:mod:`advtest.spec_contract`)."""

from __future__ import annotations

import argparse
import sys

from advtest.spec_contract import ROLES, render


def spec_command(role: str, *, as_json: bool = False) -> int:
    """Print the contract of ``role``; 1 (and a message) for an unknown role."""
    if role not in ROLES:
        print(f"advtest: unknown role {role!r}; known: {', '.join(ROLES)}", file=sys.stderr)
        return 1
    sys.stdout.write(render(role, as_json=as_json))  # type: ignore[arg-type]
    return 0


def from_args(args: argparse.Namespace) -> int:
    """``advtest spec ROLE [--json]``."""
    return spec_command(args.role, as_json=args.json)
