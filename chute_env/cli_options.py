"""The ``chute`` command line's option types and shared options: one-line usage errors, checked numbers, the trust
and controller options that several subcommands share."""

from __future__ import annotations

import argparse


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line (and exit code 2), pointing to --help."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def int_at_least(lo: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"{v}: must be >= {lo}")
        return v

    parse.__name__ = f"integer >= {lo}"
    return parse


def float_in(lo: float, hi: float):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not lo <= v <= hi:  # also rejects nan
            raise argparse.ArgumentTypeError(f"{text}: must be in [{lo}, {hi}]")
        return v

    parse.__name__ = f"number in [{lo}, {hi}]"
    return parse


SEED = int_at_least(0)


def seed_range(text: str) -> range:
    """FIRST:END (end excluded) as a range of seeds, 0 <= FIRST < END: the studies' ``--seeds``."""
    try:
        a, b = (int(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed FIRST:END, two integers") from None
    if not 0 <= a < b:
        raise argparse.ArgumentTypeError(f"{text}: allowed 0 <= FIRST < END")
    return range(a, b)


seed_range.__name__ = "FIRST:END"


def trust_options(sub: argparse.ArgumentParser, what: str) -> None:
    sub.add_argument("--trust", action="store_true", help=f"allow {what} to unpickle SB3 files that were not shipped "
                     "with chute-env (loading them runs their code: only for files you know)")
    sub.add_argument("--trust-sha256", action="append", default=[], metavar="HEX",
                     help="allow the SB3 file with this sha256 (repeatable): a checksum pinned on purpose")


# The built-in controllers (chute_env.agents registers them; a test keeps this list equal to the registry, which
# is not imported here so that `chute --help` stays fast).
CONTROLLER_NAMES = ("excite", "handover", "heuristic", "mpc", "mpc_gust", "none", "pointing", "random", "rllib", "sb3")


def controller_options(sub: argparse.ArgumentParser, default: str) -> None:
    sub.add_argument("--controller", default=default, help=f"controller name: {', '.join(CONTROLLER_NAMES)} "
                     f"(default {default})")
    sub.add_argument("--controller-arg", action="append", default=[], metavar="KEY=VALUE",
                     help="a constructor argument of the controller (repeatable), e.g. replan_s=10, path=policy/")
    trust_options(sub, "the controller")


def executor_options(sub: argparse.ArgumentParser, *, chunk: bool = True) -> None:
    """--ray / --processes / --address / --workers (and --chunk, for sweeps of drops): where the tasks run
    (chute_env.executor)."""
    g = sub.add_mutually_exclusive_group()
    g.add_argument("--ray", action="store_true", help="run the chunks as Ray tasks (extra [ray]); a private local "
                   "instance unless --address is given")
    g.add_argument("--processes", type=int_at_least(1), metavar="N", help="run the chunks in N local processes")
    sub.add_argument("--address", help="with --ray: an existing Ray cluster (HOST:PORT or auto)")
    sub.add_argument("--workers", type=int_at_least(1), metavar="N",
                     help="with --ray and no --address: CPUs of the local instance (default: all)")
    if chunk:
        sub.add_argument("--chunk", type=int_at_least(1), metavar="N", help="drops per task (default: the batch size)")


def make_cli_executor(args):
    """The executor the options of :func:`executor_options` ask for."""
    from chute_env.executor import make_executor

    if args.address and not args.ray:
        raise ValueError("--address: only with --ray")
    if args.ray:
        return make_executor("ray", address=args.address, workers=args.workers)
    if args.processes:
        return make_executor("processes", workers=args.processes)
    return make_executor("serial")
