"""A tuned parameter's declaration (``ParamSpec``: an entry of ``parameters:``) and its
kinds (``float``, ``int``, ``bool``, ``categorical``): how a declaration of each is checked, a
value drawn, a value tested and the declaration written."""

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:  # annotations only
    import optuna


class Kind:
    """One kind of parameter; ``node_types``: the ROS parameter types it can set."""

    name: ClassVar[str]
    node_types: ClassVar[tuple[str, ...]]
    numeric: ClassVar[bool] = False  # has low and high

    def problem(self, key: str, spec: 'ParamSpec') -> str | None:
        """Why ``spec`` (declared at ``key``) cannot be sampled, and the fix; None: it can."""
        return None

    def suggest(self, trial: 'optuna.Trial', name: str, spec: 'ParamSpec') -> Any:
        raise NotImplementedError

    def contains(self, spec: 'ParamSpec', value: Any) -> bool:
        raise NotImplementedError

    def declaration(self, spec: 'ParamSpec') -> dict[str, Any]:
        """``spec`` as written under ``parameters:`` in a config."""
        return {'type': self.name}


class _Range(Kind):
    numeric = True

    def problem(self, key: str, spec: 'ParamSpec') -> str | None:
        if spec.low is None or spec.high is None:
            return f'{key}: {self.name} parameters need low and high'
        if spec.low > spec.high:
            return f'{key}: low {spec.low} > high {spec.high}'
        if spec.log and spec.low <= 0:
            return f'{key}: log scale needs low > 0, got {spec.low}'
        if spec.step is not None and not spec.step > 0:
            return f'{key}.step: must be > 0, got {spec.step:g}'
        if spec.step is not None and spec.log:
            return (f'{key}: log and step cannot be combined (Optuna samples a log scale '
                    f'continuously); drop one')
        return None

    def contains(self, spec: 'ParamSpec', value: Any) -> bool:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value):
            return False
        return spec.low <= value <= spec.high and self._whole_enough(value)

    def _whole_enough(self, value: float) -> bool:
        return True

    def declaration(self, spec: 'ParamSpec') -> dict[str, Any]:
        return {'type': self.name, 'low': spec.low, 'high': spec.high,
                **({'log': True} if spec.log else {})}


class Float(_Range):
    name, node_types = 'float', ('double',)

    def suggest(self, trial: 'optuna.Trial', name: str, spec: 'ParamSpec') -> float:
        return trial.suggest_float(name, spec.low, spec.high, log=spec.log, step=spec.step)


class Int(_Range):
    name, node_types = 'int', ('integer',)

    def suggest(self, trial: 'optuna.Trial', name: str, spec: 'ParamSpec') -> int:
        return trial.suggest_int(name, int(spec.low), int(spec.high), log=spec.log,
                                 step=int(spec.step or 1))

    def _whole_enough(self, value: float) -> bool:
        return float(value).is_integer()


class Bool(Kind):
    name, node_types = 'bool', ('bool',)

    def suggest(self, trial: 'optuna.Trial', name: str, spec: 'ParamSpec') -> bool:
        return trial.suggest_categorical(name, [False, True])

    def contains(self, spec: 'ParamSpec', value: Any) -> bool:
        return isinstance(value, bool)


class Categorical(Kind):
    name, node_types = 'categorical', ('bool', 'integer', 'double', 'string')

    def problem(self, key: str, spec: 'ParamSpec') -> str | None:
        return None if spec.choices else f'{key}.choices: categorical parameters need choices'

    def suggest(self, trial: 'optuna.Trial', name: str, spec: 'ParamSpec') -> Any:
        return trial.suggest_categorical(name, spec.choices)

    def contains(self, spec: 'ParamSpec', value: Any) -> bool:
        return value in spec.choices

    def declaration(self, spec: 'ParamSpec') -> dict[str, Any]:
        return {'type': self.name, 'choices': list(spec.choices)}


KINDS: dict[str, Kind] = {kind.name: kind() for kind in (Float, Int, Bool, Categorical)}


@dataclass(frozen=True)
class ParamSpec:
    type: str                       # float | int | bool | categorical
    low: float | None = None
    high: float | None = None
    log: bool = False
    step: float | None = None
    choices: list[Any] = field(default_factory=list)

    @property
    def kind(self) -> 'Kind':
        """What the type means: how a value is drawn, checked and written."""
        return KINDS[self.type]
