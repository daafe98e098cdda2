"""A stage's command line: the YAML and its ``key.sub=value`` overrides, checked before anything is built (one
line and exit status 2 for bad input), then the stage's ``train``."""
from __future__ import annotations

import logging
import os
from typing import Any, Callable

from sam2act_ms.data.episode_file import CorruptEpisodeError
from sam2act_ms.utils.cli import input_errors, make_parser
from trainer.config import check_train_config, config_keys_help, load_train_config


def cli(prog: str, doc: str, config_cls: type, train_fn: Callable[[Any], dict], argv: list[str] | None) -> int:
    """-> exit status: 0 done, 130 stopped by Ctrl-C / SIGTERM (resumable), 2 bad input."""
    parser = make_parser(prog, doc)
    keys = ("Config keys and their defaults (the YAML sets most of them; each can be given as key.sub=value after "
            f"it):\n{config_keys_help(config_cls)}")
    parser.epilog = f"{parser.epilog}\n\n{keys}" if parser.epilog else keys
    parser.add_argument("--config", required=True, help="trainer YAML (configs/train/*.yaml)")
    parser.add_argument("overrides", nargs="*", metavar="key.sub=value",
                        help="settings over the YAML, e.g. run.steps=50 (default: none)")
    args = parser.parse_args(argv)
    with input_errors(parser, CorruptEpisodeError):
        config = load_train_config(config_cls, args.config, args.overrides)
        check_train_config(config)
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
        summary = train_fn(config)
    loss = summary["final"].get("loss", float("nan"))
    if int(os.environ.get("RANK", "0")) == 0:
        print(f"{prog}: {summary['steps']}/{summary['target_steps']} steps in {summary['seconds']} s, "
              f"final loss {loss:.4f}; checkpoint {summary['checkpoint']}")
    return 130 if summary["interrupted"] else 0
