"""The ``wheelsim`` command line.

Each sub-command lives in its own module under ``benchmarks/commands/`` and exposes
``register(subparsers) -> None``; the parser it adds sets ``func=callable(args) -> int``.
Modules are discovered automatically, so adding a command never edits this file.

User mistakes raise :class:`core.errors.WheelsimError`; they are printed as one line and the
process exits with code 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from core.errors import WheelsimError

#: MuJoCo's Python rendering backends (mujoco/__init__.py).
GL_BACKENDS = ("egl", "osmesa", "glfw", "cgl", "wgl")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wheelsim",
        description="MuJoCo simulation-and-evaluation harness for assistive powered wheelchair perception.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    import benchmarks.commands as pkg

    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"benchmarks.commands.{info.name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    os.environ.setdefault("RERUN_ANALYTICS", "0")
    gl = os.environ["MUJOCO_GL"]
    if gl not in GL_BACKENDS:
        print(f"wheelsim: error: MUJOCO_GL={gl!r}: expected one of {', '.join(GL_BACKENDS)} (egl renders off-screen "
              "on the CPU here)", file=sys.stderr)
        return 2
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except WheelsimError as exc:
        print(f"wheelsim {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
