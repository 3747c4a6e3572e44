"""Search spaces from Hydra's sweep syntax, as Optuna distributions.

=========================================  ======================================================
override                                   Optuna distribution
=========================================  ======================================================
``interval(a,b)``                          float, uniform in [a, b]
``tag(log, interval(a,b))``                float, log-uniform in [a, b] (a > 0)
``int(interval(a,b))``                     int in [a, b], both ends included
``tag(log, int(interval(a,b)))``           int, log-uniform in [a, b] (a >= 1)
``range(a,b[,s])``                         int (float if any of a, b, s is a float) on the grid
                                           of Hydra's range: a, a+s, ... while < b (> b for
                                           s < 0), so b itself is excluded; reckoned in decimal
                                           from the numbers as written; the distribution runs
                                           from the smallest to the largest with step abs(s)
``choice(a,b,...)``, ``a,b,...``           categorical over the elements (lists and dicts as the
                                           text of their override)
=========================================  ======================================================

Anything else (a plain value, ``~key``, ``key=null``) is passed to every trial unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Decimal
from typing import Any

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import (
    ChoiceSweep,
    IntervalSweep,
    Override,
    QuotedString,
    RangeSweep,
    Transformer,
    ValueType,
)
from hydra.errors import CompactHydraException, HydraException
from optuna.distributions import BaseDistribution, CategoricalDistribution, FloatDistribution, IntDistribution


class SweeperConfigError(CompactHydraException, ValueError):
    """A sweeper setting or search space refused before any trial runs; names key, value and what is allowed.

    Hydra prints a CompactHydraException as its message alone.
    """


def need(ok: bool, key: str, value: Any, allowed: str) -> None:
    if not ok:
        raise SweeperConfigError(f"{key}={value!r} is not allowed: {allowed}")


@dataclass
class Param:
    """One searched override: its Optuna name, the key element of its override and its distribution."""

    name: str
    key: str
    sweep: str
    distribution: BaseDistribution
    texts: list[str] | None = None  # a categorical's override text of each choice, in the order of the choices

    def suggest(self, trial) -> Any:
        d = self.distribution
        if isinstance(d, FloatDistribution):
            return trial.suggest_float(self.name, d.low, d.high, step=d.step, log=d.log)
        if isinstance(d, IntDistribution):
            return trial.suggest_int(self.name, d.low, d.high, step=d.step, log=d.log)
        return trial.suggest_categorical(self.name, d.choices)

    def override(self, value: Any) -> str:
        """The override that gives this parameter ``value`` (a value this distribution holds)."""
        if self.texts is not None:
            i = next(i for i, c in enumerate(self.distribution.choices) if type(c) is type(value) and c == value)
            return f"{self.key}={self.texts[i]}"
        return f"{self.key}={value!r}" if isinstance(value, float) else f"{self.key}={value}"

    def example(self) -> Any:
        """A value of the space, for composing one trial's config before any is asked."""
        d = self.distribution
        return d.choices[0] if isinstance(d, CategoricalDistribution) else d.low

    def describe(self) -> dict:
        d = self.distribution
        if isinstance(d, CategoricalDistribution):
            return {"sweep": self.sweep, "type": "categorical", "choices": list(d.choices)}
        kind = "float" if isinstance(d, FloatDistribution) else "int"
        return {"sweep": self.sweep, "type": kind, "low": d.low, "high": d.high, "log": d.log, "step": d.step}


def _text(key: str, value: Any) -> str:
    """A ``params`` value as the text after ``=``: a sweep string, or a scalar (a fixed value)."""
    if isinstance(value, str):
        return value
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    need(False, key, value, "a sweep string such as 'interval(0,1)' or 'choice(a,b)', or a plain value")
    raise AssertionError  # unreachable


def _flatten(params: dict, prefix: str = "") -> dict[str, Any]:
    """``{scene: {k_b: ...}}`` (from ``+hydra.sweeper.params.scene.k_b=...``) as ``{scene.k_b: ...}``."""
    flat = {}
    for k, v in params.items():
        if isinstance(v, dict):
            flat.update(_flatten(v, f"{prefix}{k}."))
        else:
            flat[f"{prefix}{k}"] = v
    return flat


def _ident(o: Override) -> str:
    return o.key_or_group if o.package is None else f"{o.key_or_group}@{o.package}"


def parse(params: dict, arguments: list[str]) -> tuple[list[Param], list[str]]:
    """The searched parameters and the fixed overrides, from ``hydra.sweeper.params`` and the command line.

    A key given in both takes the command line's value.
    """
    parser = OverridesParser.create()
    merged: dict[str, tuple[str, Override]] = {}
    for key, value in _flatten(params).items():
        where = f"hydra.sweeper.params.{key}"
        line = f"{key}={_text(where, value)}"
        try:
            o = parser.parse_override(line)
        except HydraException as exc:
            raise SweeperConfigError(f"{where}={value!r} is not a valid override value: {exc}") from None
        merged[_ident(o)] = (where, o)
    for line in arguments:
        o = parser.parse_override(line)
        merged[_ident(o)] = (o.key_or_group, o)
    space, fixed = [], []
    for where, o in merged.values():
        if not o.is_sweep_override():
            assert o.input_line is not None
            fixed.append(o.input_line)
        else:
            space.append(_param(where, o))
    return space, fixed


def _range(where: str, sweep: str, r: RangeSweep) -> BaseDistribution:
    """start + k step for k = 0, 1, ... while before stop, in decimal from the numbers as written.

    (Hydra's own float range steps in binary: range(0,0.9,0.3) would end at 0.8999999999999999.)
    """
    start, stop, step = (Decimal(str(v)) for v in (r.start, r.stop, r.step))
    need(step != 0, where, sweep, "a range whose step is not 0")
    n = math.ceil((stop - start) / step)
    need(n >= 1, where, sweep, "a range that holds a value (Hydra's range excludes stop)")
    last = start + (n - 1) * step
    low, high = min(start, last), max(start, last)
    if all(isinstance(v, int) for v in (r.start, r.stop, r.step)):
        return IntDistribution(int(low), int(high), step=int(abs(step)))
    return FloatDistribution(float(low), float(high), step=float(abs(step)))


def _param(where: str, o: Override) -> Param:
    sweep = o.get_value_string()
    value = o.value()
    tags = set(getattr(value, "tags", None) or ())
    allowed_tags = "only tag(log, interval(a,b)), or tag(log, int(interval(a,b)))"
    if o.value_type == ValueType.GLOB_CHOICE_SWEEP:
        need(False, where, sweep, "glob() is not searched: list the options with choice(a,b,...)")
    if o.is_interval_sweep():
        assert isinstance(value, IntervalSweep)
        need(tags <= {"log"}, where, sweep, allowed_tags)
        log = "log" in tags
        lo, hi = value.start, value.end
        need(math.isfinite(lo) and math.isfinite(hi), where, sweep, "finite bounds")
        need(lo < hi, where, sweep, "interval(low,high) with low < high")
        if isinstance(lo, int) and isinstance(hi, int):
            need(not log or lo >= 1, where, sweep, "a log interval of integers needs low >= 1")
            dist: BaseDistribution = IntDistribution(lo, hi, log=log)
        else:
            need(not log or lo > 0, where, sweep, "a log interval needs low > 0")
            dist = FloatDistribution(float(lo), float(hi), log=log)
        return Param(_ident(o), o.get_key_element(), sweep, dist)
    need(not tags, where, sweep, allowed_tags)
    if o.is_range_sweep():
        assert isinstance(value, RangeSweep)
        return Param(_ident(o), o.get_key_element(), sweep, _range(where, sweep, value))
    items = value.list if isinstance(value, ChoiceSweep) else list(value)  # shuffle() ignored: order kept
    choices, texts = [], []
    for item in items:
        text = Transformer.str(item)
        if isinstance(item, QuotedString):
            choice: Any = item.text
        elif item is None or isinstance(item, (bool, int, float, str)):
            choice = item
        else:  # a list or a dict: Optuna's categories are scalars
            choice = text
        need(
            not any(type(c) is type(choice) and c == choice for c in choices),
            where,
            sweep,
            "a choice whose values differ from one another",
        )
        choices.append(choice)
        texts.append(text)
    return Param(_ident(o), o.get_key_element(), sweep, CategoricalDistribution(choices), texts)
