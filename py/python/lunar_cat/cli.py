"""The ``lunar_cat`` command line.

``lunar_cat export-onnx CHECKPOINT OUT.onnx [--opset N]`` writes the ONNX actor and its JSON
contract (``OUT.json``); see :mod:`lunar_cat.onnx_export`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def _parser() -> argparse.ArgumentParser:
    from .onnx_export import DEFAULT_OPSET

    p = argparse.ArgumentParser(prog="lunar_cat", description="lunar_cat tools.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)
    e = sub.add_parser(
        "export-onnx",
        help="export a policy file or checkpoint to ONNX with a JSON contract",
        description=(
            "Export the actor of a lunar_cat policy file or training checkpoint to ONNX: input `obs` "
            "[batch, 261] float32, outputs `action` (Gaussian mean) and `joint_targets` (PD targets, "
            "rad), both [batch, 18], with observation normalisation baked in. The JSON contract "
            "(observation layout and normalisation, action scales, default pose, joint names, "
            "rates, network config, source SHA-256) is written beside OUT with the suffix .json."
        ),
    )
    e.add_argument("checkpoint", metavar="CHECKPOINT", help="policy.safetensors or checkpoint.safetensors")
    e.add_argument("out", metavar="OUT.onnx", help="ONNX file to write (the contract goes to OUT.json)")
    e.add_argument(
        "--opset", type=int, default=DEFAULT_OPSET, metavar="N", help=f"ONNX opset (default {DEFAULT_OPSET})"
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status (0 on success, 1 on error, 2 on bad usage)."""
    args = _parser().parse_args(argv)
    if args.command == "export-onnx":
        from .onnx_export import PolicyFileError, export_onnx

        try:
            onnx_path, contract_path, contract = export_onnx(args.checkpoint, args.out, args.opset)
        except (ImportError, OSError, PolicyFileError, ValueError) as e:
            print(f"lunar_cat export-onnx: error: {e}", file=sys.stderr)
            return 1
        rates = contract["rates"]
        print(
            f"wrote {onnx_path} (opset {contract['onnx']['opset']}, actor "
            f"{contract['network']['actor_hidden']}, {rates['policy_hz']:g} Hz) and {contract_path}"
        )
        return 0
    raise AssertionError(f"unhandled command {args.command}")


if __name__ == "__main__":
    sys.exit(main())
