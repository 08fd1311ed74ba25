"""``wheelsim view RUN_DIR_OR_RRD``: open a Rerun recording of a run in the viewer (reads only).

* ``FILE.rrd``: that file.
* ``RUN_DIR``: the ``.rrd`` files directly in it (e.g. the merged file when ``--rerun`` pointed
  there); else the per-scenario files the sweep wrote to ``RUN_DIR/rerun/`` (empty files, left by
  failures-only mode for scenarios without failures, are skipped), opened together with the
  wheelsim blueprint (written to a temporary folder, never into the run directory).

Every file is read back first; one that is not a Rerun recording is an error (exit 2). Where a
display exists (``$DISPLAY`` or ``$WAYLAND_DISPLAY``) it starts the viewer that comes with rerun-sdk
(``rerun FILE...``); otherwise, or with ``--print``, it prints the files, what they hold
(recordings, frames) and the command to open them on a machine with a display.
"""

from __future__ import annotations

import os
from pathlib import Path
import shlex
import subprocess
import tempfile

from core.errors import WheelsimError


def register(sub) -> None:
    p = sub.add_parser("view", help="open a run's Rerun recording (or say where it is when there is no display)",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("path", metavar="RUN_DIR_OR_RRD", help="a .rrd file or a run directory")
    p.add_argument("--print", dest="print_only", action="store_true",
                   help="do not start the viewer; print where the recording is and how to open it")
    p.set_defaults(func=run)


def find_recordings(path: Path) -> tuple[list[Path], bool]:
    """The ``.rrd`` files to open for ``path`` and whether the blueprint must be added.

    Raises:
        WheelsimError: when ``path`` does not exist or holds no recording.
    """
    path = Path(path)
    if not path.exists():
        raise WheelsimError(f"{path}: no such file or directory; expected a .rrd file or a run directory")
    if path.is_file():
        if path.suffix != ".rrd":
            raise WheelsimError(f"{path}: expected a .rrd file (Rerun recording) or a run directory")
        if path.stat().st_size == 0:
            raise WheelsimError(f"{path}: empty recording (failures-only mode, and this scenario had no failures)")
        return [path], False
    top = sorted(p for p in path.glob("*.rrd") if p.is_file() and p.stat().st_size > 0)
    if top:
        return top, False
    per_scenario = sorted(p for p in (path / "rerun").glob("*.rrd") if p.is_file() and p.stat().st_size > 0)
    if per_scenario:
        return per_scenario, True
    raise WheelsimError(f"{path}: no Rerun recording found (looked for *.rrd in it and in {path / 'rerun'}); "
                        f"record a run with `wheelsim table1 --rerun FILE.rrd`")


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run(args) -> int:
    from benchmarks.viz.blueprint import write_blueprint
    from benchmarks.viz.rrd import describe, rerun_cli

    files, add_blueprint = find_recordings(Path(args.path))
    lines = [describe(f) for f in files]  # raises WheelsimError (exit 2) for a file Rerun cannot read
    exe = rerun_cli()
    if has_display() and not args.print_only:
        env = dict(os.environ, RERUN_ANALYTICS="0")
        with tempfile.TemporaryDirectory(prefix="wheelsim_view_") as tmp:
            opened = ([write_blueprint(Path(tmp) / "wheelsim.rbl")] if add_blueprint else []) + list(files)
            cmd = [exe, *map(str, opened)]
            print(f"opening {len(files)} file(s) in the Rerun viewer: {shlex.join(cmd)}")
            return subprocess.call(cmd, env=env)
    why = "--print given" if args.print_only else "no display ($DISPLAY and $WAYLAND_DISPLAY are unset)"
    print(f"Rerun recording ({why}):")
    print("\n".join("  " + line for line in lines))
    print("open it where a display exists with:")
    print(f"  {shlex.join([exe, *map(str, files)])}")
    if add_blueprint:
        print("(per-scenario files: `wheelsim view PATH` there adds the wheelsim blueprint, the layout; "
              "the viewer lists one recording per scenario, named by its id)")
    else:
        print("(or `wheelsim view PATH` there; the viewer lists one recording per scenario, named by its id)")
    return 0
