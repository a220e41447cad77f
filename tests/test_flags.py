"""Options built from a config's fields: one definition of each setting, for the flag and the config."""

from __future__ import annotations

import argparse
import dataclasses

import pytest

from robonet.cli import build_parser
from robonet.flags import add_config_flags, config_from_args
from robonet.train.config import TrainConfig


def _parser(**kwargs) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="t", exit_on_error=False)
    add_config_flags(parser, TrainConfig, **kwargs)
    return parser


def test_defaults_give_the_config_s_own_defaults():
    args = _parser().parse_args([])
    assert config_from_args(TrainConfig, args) == TrainConfig()


def test_every_kind_of_field_reads_what_a_user_types():
    args = _parser().parse_args(["--data", "d", "--img-size", "24x32", "--balance-by", "robot, camera",
                                 "--minutes", "1.5", "--no-channels-last", "--use-state", "--workers", "3",
                                 "--loss", "l2", "--where", "robot == 'kuka'"])
    cfg = config_from_args(TrainConfig, args)
    assert (cfg.data, cfg.img_size, cfg.balance_by) == ("d", (24, 32), ["robot", "camera"])
    assert (cfg.budget_minutes, cfg.channels_last, cfg.use_state, cfg.num_workers) == (1.5, False, True, 3)
    assert (cfg.loss, cfg.where) == ("l2", "robot == 'kuka'")


def test_every_field_is_an_option_unless_skipped():
    parser = _parser(skip=("model",))
    dests = {a.dest for a in parser._actions}  # noqa: SLF001
    assert {f.name for f in dataclasses.fields(TrainConfig)} - dests == {"model"}


@pytest.mark.parametrize("argv", [["--img-size", "48"], ["--loss", "l3"], ["--steps", "many"]])
def test_a_malformed_value_is_a_usage_error(argv):
    with pytest.raises(argparse.ArgumentError):
        _parser().parse_args(argv)


def test_required_fields_have_no_default():
    with pytest.raises(SystemExit):
        _parser(required=("data",)).parse_args([])


def test_train_and_finetune_share_the_config_s_options():
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))  # noqa: SLF001
    train, finetune = sub.choices["train"], sub.choices["finetune"]
    options = lambda p: {s for a in p._actions for s in a.option_strings}  # noqa: E731, SLF001
    assert options(train) - options(finetune) == {"--model"}
    assert options(finetune) - options(train) == {"--ckpt"}
    assert "(default: 48x64)" in train.format_help()


def test_the_push_benchmark_options_are_its_config_s_fields():
    from robonet.control.push_config import ControlBenchConfig

    parser = argparse.ArgumentParser(prog="t", exit_on_error=False)
    add_config_flags(parser, ControlBenchConfig, skip=("oracle", "learned"))
    assert config_from_args(ControlBenchConfig, parser.parse_args([])) == ControlBenchConfig()
    cfg = config_from_args(ControlBenchConfig, parser.parse_args(
        ["--robots", "panda, widowx", "--tasks", "3", "--policies", "random,learned-tracked", "--radius", "0.04"]))
    assert (cfg.robots, cfg.per_robot, cfg.policies, cfg.radius) == (
        ("panda", "widowx"), 3, ("random", "learned-tracked"), 0.04)
    with pytest.raises(argparse.ArgumentError, match="unknown robot pandas"):  # the field's own parser
        parser.parse_args(["--robots", "pandas"])
