"""A stage's command line: the YAML and its ``key.sub=value`` overrides, checked before anything is built (one
line and exit status 2 for bad input), then the stage's ``train``."""
from __future__ import annotations

import importlib
import logging
import os
from typing import Any

from sam2act_ms.utils.cli import InputError, command_name, input_errors, parse_command
from trainer.config import check_train_config, load_train_config


def cli(prog: str, doc: str, config_cls: type, loop_module: str, argv: list[str] | None) -> int:
    """Parse and check the stage's config, then run ``<loop_module>.train`` (imported only then, so ``--help`` and bad
    input answer before torch loads) -> exit status: 0 done, 130 stopped by Ctrl-C / SIGTERM (resumable), 2 bad
    input."""
    def load(path: str | None, overrides: list[str]) -> Any:
        if path is None:
            raise InputError("--config is required: the stage's YAML (configs/train/*.yaml)")
        return load_train_config(config_cls, path, overrides)

    config = parse_command(prog, doc, config_cls, argv, load=load)
    from sam2act_ms.data.episode_file import CorruptEpisodeError  # h5py: after the command line is parsed

    with input_errors(command_name(prog), CorruptEpisodeError):
        check_train_config(config)
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
        summary = importlib.import_module(loop_module).train(config)
    loss = summary["final"].get("loss", float("nan"))
    if int(os.environ.get("RANK", "0")) == 0:
        print(f"{prog}: {summary['steps']}/{summary['target_steps']} steps in {summary['seconds']} s, "
              f"final loss {loss:.4f}; checkpoint {summary['checkpoint']}")
    return 130 if summary["interrupted"] else 0
