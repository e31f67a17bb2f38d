"""``advtest export --onnx ZIP --out FILE.onnx``: an SB3 policy zip as an ONNX model.

The exporter is :func:`advtest.agents.onnx_policy.export_onnx`; onnx is imported there, inside
the function (an optional extra).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from advtest.agents.onnx_policy import export_onnx
from advtest.agents.policies import PolicyError


def export_command(spec: str, out: Path, *, trust: bool | None = None) -> int:
    """``advtest export --onnx ZIP --out FILE.onnx``."""
    if out.suffix != ".onnx":
        raise PolicyError(f"--out must end in .onnx, got {out}")
    export_onnx(spec, out, trust=trust)
    print(f"wrote {out}")
    return 0


def from_args(args: argparse.Namespace) -> int:
    """``advtest export --onnx ZIP --out FILE.onnx``."""
    return export_command(args.onnx, args.out)
