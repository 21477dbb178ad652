"""Thin wrapper: ``python bench/bench_simulate.py [--episodes N] [--json]`` = ``imitate bench simulate``."""

import sys

from cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "simulate", *sys.argv[1:]]))
