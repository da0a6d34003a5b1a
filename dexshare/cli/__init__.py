"""The ``dexshare`` command line. Each layer contributes its commands in a module of this package.

Commands are imported only when invoked (:class:`LazyGroup`), so ``dexshare --help`` stays fast.
"""

from __future__ import annotations

import importlib
from typing import Any

import click


class LazyGroup(click.Group):
    """A click group whose sub-commands are ``"module:attribute"`` strings imported on first use."""

    def __init__(self, *args: Any, lazy: dict[str, str] | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.lazy = dict(lazy or {})

    def list_commands(self, ctx: click.Context) -> list[str]:
        """Eager and lazy sub-command names, sorted."""
        return sorted(set(super().list_commands(ctx)) | set(self.lazy))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        """Import a lazy sub-command on first use."""
        if cmd_name in self.lazy:
            module, attr = self.lazy[cmd_name].split(":")
            cmd = getattr(importlib.import_module(module), attr)
            if not isinstance(cmd, click.Command):
                raise TypeError(f"{self.lazy[cmd_name]} is not a click command")
            return cmd
        return super().get_command(ctx, cmd_name)


# Sub-commands of `dexshare`, one line each; layers add theirs here.
COMMANDS: dict[str, str] = {
    "bench": "dexshare.cli.bench:bench",
    "calibrate": "dexshare.cli.calibrate:calibrate",
    "collect": "dexshare.cli.learn:collect",
    "demo": "dexshare.cli.demo:demo",
    "downstream": "dexshare.cli.learn:downstream",
    "models": "dexshare.cli.retarget:models",
    "robots": "dexshare.cli.robots:robots",
    "results": "dexshare.cli.results:results",
    "retarget": "dexshare.cli.retarget:retarget",
    "study": "dexshare.cli.learn:study",
    "tasks": "dexshare.cli.tasks:tasks",
    "teleop": "dexshare.cli.teleop:teleop",
    "train": "dexshare.cli.learn:train",
    "viz": "dexshare.cli.viz:viz",
}

# Sub-commands of `dexshare bench`, one line each; every benchmark prints one JSON line with --json.
BENCHMARKS: dict[str, str] = {
    "assist": "dexshare.cli.bench_assist:bench_assist",
    "autonomy": "dexshare.cli.bench_autonomy:bench_autonomy",
    "experts": "dexshare.cli.tasks:bench_experts",
    "dataset": "dexshare.cli.bench_dataset:bench_dataset",
    "dataset-reads": "dexshare.cli.bench_dataset:bench_dataset_reads",
    "blend": "dexshare.cli.bench_blend:bench_blend",
    "fk": "dexshare.cli.bench:bench_fk",
    "influence": "dexshare.cli.bench_blend:bench_influence",
    "lerobot": "dexshare.cli.bench_lerobot:bench_lerobot",
    "loop": "dexshare.cli.bench_loop:bench_loop",
    "operator": "dexshare.cli.calibrate:bench_operator",
    "operators": "dexshare.cli.calibrate:bench_operators",
    "train": "dexshare.cli.bench_blend:bench_train",
    "retarget": "dexshare.cli.bench_retarget:bench_retarget",
    "teleop": "dexshare.cli.teleop:bench_teleop",
    "video": "dexshare.cli.bench_video:bench_video",
    "viz": "dexshare.cli.viz:bench_viz",
}


@click.group(cls=LazyGroup, lazy=COMMANDS, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="dexshare")
def main() -> None:
    """dexshare: teleoperation with a learned assistant sharing control."""
