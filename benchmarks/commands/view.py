"""``wheelsim view RUN_DIR_OR_RRD``: open a Rerun recording of a run in the viewer.

* ``FILE.rrd``: that file.
* ``RUN_DIR``: the ``.rrd`` files directly in it (e.g. the merged file when ``--rerun`` pointed
  there); else the per-scenario files the sweep wrote to ``RUN_DIR/rerun/`` (empty files, left by
  failures-only mode for scenarios without failures, are skipped), opened together with the
  wheelsim blueprint (written to ``RUN_DIR/rerun/wheelsim.rbl``).

Where a display exists (``$DISPLAY`` or ``$WAYLAND_DISPLAY``) it starts the viewer that comes
with rerun-sdk (``rerun FILE...``); otherwise, or with ``--print``, it prints the files, what they
hold (recordings, frames) and the command to open them on a machine with a display.
"""

from __future__ import annotations

import os
from pathlib import Path
import shlex
import subprocess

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
        if path.suffix not in (".rrd", ".rbl"):
            raise WheelsimError(f"{path}: expected a .rrd file (Rerun recording) or a run directory")
        if path.stat().st_size == 0:
            raise WheelsimError(f"{path}: empty recording (failures-only mode, and this scenario had no failures)")
        return [path], False
    top = sorted(p for p in path.glob("*.rrd") if p.stat().st_size > 0)
    if top:
        return top, False
    per_scenario = sorted(p for p in (path / "rerun").glob("*.rrd") if p.stat().st_size > 0)
    if per_scenario:
        return per_scenario, True
    raise WheelsimError(f"{path}: no Rerun recording found (looked for *.rrd in it and in {path / 'rerun'}); "
                        f"record a run with `wheelsim table1 --rerun FILE.rrd`")


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _describe(files: list[Path]) -> list[str]:
    from benchmarks.viz_rerun import OUTCOME, read_recordings

    lines = []
    for f in files:
        try:
            recs = read_recordings(f, entities=[OUTCOME + "/log"])
        except Exception as exc:  # a file Rerun cannot read: say so, do not fail the listing
            lines.append(f"  {f}  ({f.stat().st_size / 2**20:.1f} MiB; unreadable: {exc})")
            continue
        frames = sum(len(v.get(OUTCOME + "/log", [])) for v in recs.values())
        lines.append(f"  {f}  ({f.stat().st_size / 2**20:.1f} MiB, {len(recs)} recording(s), {frames} frame(s))")
    return lines


def run(args) -> int:
    from benchmarks.viz_rerun import rerun_cli, write_blueprint

    files, add_blueprint = find_recordings(Path(args.path))
    opened = list(files)
    if add_blueprint:
        opened.insert(0, write_blueprint(files[0].parent / "wheelsim.rbl"))
    exe = rerun_cli()
    cmd = [exe, *map(str, opened)]
    if has_display() and not args.print_only:
        env = dict(os.environ, RERUN_ANALYTICS="0")
        print(f"opening {len(files)} file(s) in the Rerun viewer: {shlex.join(cmd)}")
        return subprocess.call(cmd, env=env)
    why = "--print given" if args.print_only else "no display ($DISPLAY and $WAYLAND_DISPLAY are unset)"
    print(f"Rerun recording ({why}):")
    print("\n".join(_describe(files)))
    print("open it where a display exists with:")
    print(f"  {shlex.join(cmd)}")
    print("(or `wheelsim view PATH` there; the viewer lists one recording per scenario, named by its id)")
    return 0
