"""`wheelsim table3` and `wheelsim bench laser` are registered; bad arguments exit with code 2."""

from __future__ import annotations

from benchmarks.cli import build_parser, main
from benchmarks.commands.bench import available


def test_table3_and_bench_laser_are_registered():
    args = build_parser().parse_args(["table3", "--out", "x", "--quick"])
    assert args.command == "table3" and args.quick and args.out == "x"
    assert "laser" in available()


def test_bad_counts_exit_2(capsys):
    assert main(["table3", "--trials", "0", "--out", "/nonexistent/never-written"]) == 2
    assert "--trials" in capsys.readouterr().err
