"""The settings schema: a config field says, beside its type and limits, whether it is a
command-line flag and whether a resumed run may change it. The CLI builds every
``drivelab train METHOD`` option from this, and :func:`learn.base.check_resume` its rule,
so a setting is declared once.

    pop: int = setting(32, "population size", flag=True, ge=2)
    generations: int = setting(10, "generations to evolve", flag=True, resumable=True, ge=1)

A field a subclass declares again without ``setting`` keeps what its parent said (only
the default changes). Names from a registry (rewards, track styles) are checked against
it with :class:`OneOf`, so the allowed values are written once, where they live.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, model_validator
from pydantic.fields import FieldInfo
from pydantic_core import core_schema

from ..envs.rewards import REWARDS
from ..models import MODELS
from ..parallel.tasks import BACKENDS
from ..sim.tracks import GENERATED_STYLES


class Section(BaseModel):
    """A group of settings (a whole config, or a section of one such as ``es:``): unknown
    keys are refused, and inf and nan are never a setting."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


def setting(default: Any = ..., help: str | None = None, *, flag: bool | str = False, repeat: bool = False,
            resumable: bool = False, **limits) -> Any:
    """A config field: pydantic's ``Field`` (``default``, the ``help`` as its description,
    ``limits`` such as ``ge=1``) marked as a CLI flag (``--name-with-dashes``, or the name
    given; ``repeat``: a list given by repeating the flag rather than as a comma list) and
    as ``resumable``."""
    extra = {k: v for k, v in (("flag", flag), ("repeat", repeat), ("resumable", resumable)) if v}
    return Field(default, description=help, json_schema_extra=extra or None, **limits)


@dataclass(frozen=True)
class OneOf:
    """``Annotated[str, OneOf("reward", names)]``: a name from a registry; a bad one is
    refused with the names listed."""

    kind: str
    names: tuple[str, ...]

    def __get_pydantic_core_schema__(self, source, handler):
        def check(value):
            if value not in self.names:
                raise ValueError(f"unknown {self.kind} {value!r}; expected one of {', '.join(self.names)}")
            return value

        return core_schema.no_info_after_validator_function(check, handler(source))


class ModelSpec(Section):
    """A network, named the same way by every method: ``{name: pilotnet}``, or with its
    arguments ``{name: mlp, sizes: [16, 1]}`` (``models.MODELS`` lists the names; a bare
    ``pilotnet`` is the model with its defaults). The name is checked with the config; the
    arguments are the model's own, so the model checks them when it is built."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)
    name: Annotated[str, OneOf("model", tuple(MODELS))] = Field(description="the model's name in models.MODELS")

    @model_validator(mode="before")
    @classmethod
    def _a_bare_name(cls, value):
        return {"name": value} if isinstance(value, str) else value

    @property
    def kwargs(self) -> dict:
        """The model's arguments (everything but its name)."""
        return dict(self.model_extra or {})

    def spec(self, **more) -> dict:
        """The spec ``models.build_model`` takes: the name first, then ``more``, then the arguments."""
        return {"name": self.name, **more, **self.kwargs}


RewardName = Annotated[str, OneOf("reward", tuple(REWARDS))]
StyleName = Annotated[str, OneOf("style", GENERATED_STYLES)]
BackendName = Annotated[str, OneOf("backend", BACKENDS)]


@dataclass(frozen=True)
class Flag:
    """One command-line option of a config: ``--name`` sets ``path`` (dotted for a section)."""

    name: str
    path: str
    annotation: Any
    help: str
    repeat: bool


def _meta(cls: type[BaseModel], name: str) -> tuple[dict, str | None]:
    """A field's flag/resumable marks and description, each from the nearest class in the
    hierarchy that states it (a redeclared field keeps its parent's)."""
    extra, description = None, None
    for klass in cls.__mro__:
        info: FieldInfo | None = getattr(klass, "__pydantic_fields__", {}).get(name)
        if info is not None:
            extra = extra if extra is not None else info.json_schema_extra
            description = description or info.description
    return dict(extra or {}), description


def choices(info: FieldInfo) -> tuple[str, ...]:
    """The allowed names of a field (empty when free): its registry (``OneOf``, on the field or
    inside an ``Optional``), else its Literal of strings."""
    annotations = (info.annotation, *typing.get_args(info.annotation))
    for meta in (*info.metadata, *(m for a in annotations for m in getattr(a, "__metadata__", ()))):
        if isinstance(meta, OneOf):
            return meta.names
    for arg in annotations:
        if typing.get_origin(arg) is typing.Literal:
            values = typing.get_args(arg)
            return tuple(values) if all(isinstance(v, str) for v in values) else ()
    return ()


def _sections(cls: type[BaseModel]):
    """(dotted prefix, model class) for the config and each of its nested settings sections."""
    yield "", cls
    for name, info in cls.model_fields.items():
        sub = info.annotation
        if isinstance(sub, type) and issubclass(sub, BaseModel):
            yield f"{name}.", sub


def flags(cls: type[BaseModel]) -> dict[str, Flag]:
    """Every CLI flag of a config, by flag name; the help lists a named field's choices."""
    out: dict[str, Flag] = {}
    for prefix, section in _sections(cls):
        for name, info in section.model_fields.items():
            meta, description = _meta(section, name)
            if not meta.get("flag"):
                continue
            flag = meta["flag"] if isinstance(meta["flag"], str) else name.replace("_", "-")
            names = choices(info)
            text = description or ""
            if names:
                text = f"{text}: {' | '.join(names)}" if text else " | ".join(names)
            if flag in out:
                raise TypeError(f"{cls.__name__}: --{flag} is declared by {out[flag].path} and {prefix}{name}")
            if info.annotation is ModelSpec:  # --model NAME names it; --set model.KEY=V gives its arguments
                out[flag] = Flag(flag, f"{prefix}{name}.name", str, text, False)
                continue
            out[flag] = Flag(flag, prefix + name, info.annotation, text, bool(meta.get("repeat")))
    return out


def resumable(cls: type[BaseModel]) -> set[str]:
    """Dotted paths of the settings a resumed run may change."""
    return {prefix + name for prefix, section in _sections(cls) for name in section.model_fields
            if _meta(section, name)[0].get("resumable")}
