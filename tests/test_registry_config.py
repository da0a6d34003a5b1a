from dataclasses import dataclass, field
from typing import Literal

import pytest

from dexshare.config import from_mapping, load_yaml
from dexshare.errors import (
    ConfigError,
    DexshareError,
    DuplicateNameError,
    InvalidFieldError,
    MissingFieldError,
    UnknownFieldError,
    UnknownNameError,
)
from dexshare.registry import Registry


def test_registry_rejects_duplicates_and_lists_names_on_miss():
    reg: Registry[int] = Registry("widget")
    reg.register("b", 2)
    reg.register("a", 1)
    assert reg.get("a") == 1
    assert reg.names() == ["a", "b"]
    with pytest.raises(DuplicateNameError, match="'a'"):
        reg.register("a", 3)
    with pytest.raises(UnknownNameError) as exc:
        reg.get("c")
    assert "a, b" in str(exc.value) and exc.value.valid == ("a", "b")
    with pytest.raises(DexshareError):
        reg.register("", 4)


@dataclass(frozen=True)
class Inner:
    gain: float = 1.0


@dataclass(frozen=True)
class Outer:
    name: str
    mode: Literal["fast", "slow"]
    sizes: tuple[int, ...] = ()
    inner: Inner = field(default_factory=Inner)
    table: dict[str, int] = field(default_factory=dict)

    def __post_init__(self):
        if any(s <= 0 for s in self.sizes):
            raise InvalidFieldError("sizes", self.sizes, "positive integers")


def test_from_mapping_converts_and_validates():
    cfg = from_mapping(Outer, {"name": "x", "mode": "fast", "sizes": [1, 2], "inner": {"gain": 3}, "table": {"a": 1}})
    assert cfg.sizes == (1, 2) and cfg.inner.gain == 3.0 and isinstance(cfg.inner.gain, float)
    with pytest.raises(UnknownFieldError) as exc:
        from_mapping(Outer, {"name": "x", "mode": "fast", "szes": [1]})
    assert "sizes" in str(exc.value) and "szes" in str(exc.value)
    with pytest.raises(MissingFieldError, match="'mode'"):
        from_mapping(Outer, {"name": "x"})
    with pytest.raises(InvalidFieldError, match="'fast'"):
        from_mapping(Outer, {"name": "x", "mode": "medium"})
    with pytest.raises(InvalidFieldError, match="integer"):
        from_mapping(Outer, {"name": "x", "mode": "fast", "sizes": ["a"]})
    with pytest.raises(InvalidFieldError, match="positive"):
        from_mapping(Outer, {"name": "x", "mode": "fast", "sizes": [0]})
    with pytest.raises(UnknownFieldError, match=r"inner\.gain"):
        from_mapping(Outer, {"name": "x", "mode": "fast", "inner": {"gian": 1}})


def test_load_yaml_errors_name_the_file(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("name: x\nmode: [unclosed\n")
    with pytest.raises(ConfigError, match=str(p)):
        load_yaml(Outer, p)
    with pytest.raises(ConfigError, match="does not exist"):
        load_yaml(Outer, tmp_path / "missing.yaml")


def test_registry_loads_builtins_once_on_first_use():
    calls = []

    def builtins(reg):
        calls.append(1)
        reg.register("builtin", 0)

    reg: Registry[int] = Registry("widget", builtins=builtins)
    assert calls == []
    reg.register("user", 1)  # a user registration first still sees (and cannot shadow) the built-ins
    assert calls == [1] and reg.names() == ["builtin", "user"] and "builtin" in reg and len(reg) == 2
    with pytest.raises(DuplicateNameError):
        reg.register("builtin", 2)
    assert calls == [1]
