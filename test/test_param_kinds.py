"""Contract of every parameter kind: what it draws it contains, its declaration reads back
as the same space, a declaration it cannot sample is named with its key."""

import optuna
import pytest

from lidartune_ros.config.param_kinds import KINDS
from lidartune_ros.config.schema import ParamSpec

SPACES = {'float': ParamSpec('float', 0.1, 4.0, log=True), 'int': ParamSpec('int', 2, 9),
          'bool': ParamSpec('bool'), 'categorical': ParamSpec('categorical',
                                                               choices=['a', 3, 1.5])}
BROKEN = {'float': ParamSpec('float', 0.0, 1.0, log=True), 'int': ParamSpec('int', 5, 1),
          'categorical': ParamSpec('categorical')}


def test_every_kind_is_covered():
    assert set(SPACES) == set(KINDS)


@pytest.mark.parametrize('name', sorted(KINDS))
def test_what_a_kind_draws_it_contains_and_its_declaration_reads_back(name):
    spec = SPACES[name]
    assert spec.kind is KINDS[name] and spec.kind.problem('parameters.x', spec) is None
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    drawn = [spec.kind.suggest(study.ask(), 'x', spec) for _ in range(40)]
    assert all(spec.kind.contains(spec, v) for v in drawn)
    assert len({repr(v) for v in drawn}) > 1  # it varies
    again = ParamSpec(**spec.kind.declaration(spec))
    assert again.kind is spec.kind and again.kind.declaration(again) == spec.kind.declaration(spec)


@pytest.mark.parametrize('name', sorted(KINDS))
def test_a_kind_refuses_values_outside_its_space(name):
    spec = SPACES[name]
    outside = {'float': [5.0, 0.01, float('nan'), True, 'x'], 'int': [10, 2.5, False],
               'bool': [0, 'true'], 'categorical': ['b', 2]}[name]
    assert not any(spec.kind.contains(spec, v) for v in outside)


@pytest.mark.parametrize('name', sorted(BROKEN))
def test_a_declaration_a_kind_cannot_sample_is_named_by_its_key(name):
    problem = BROKEN[name].kind.problem('parameters.x', BROKEN[name])
    assert problem and problem.startswith('parameters.x')
