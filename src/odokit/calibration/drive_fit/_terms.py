"""A drive noise's fields as the variance terms of the likelihood (derivation 5 of
:mod:`odokit.calibration.drive_fit`): each field's covariance, alone, proportional to its
square (a standard-deviation density, odokit's noises) or to itself (a variance), and the
fields' covariances adding."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from odokit.core.checks import FloatArray
from odokit.core.drives.base import Drive, DriveNoise
from odokit.core.drives.propagation import motion_covariance
from odokit.errors import OdokitInputError

__all__ = ["NoiseTerms", "noise_leaves", "noise_terms"]

_PROBE_SCALE = 1e-3  # a field's probe value when the start model has it at 0
_RTOL = 1e-7  # proportionality and additivity, relative to the covariance's size


def noise_leaves(noise: Any, path: tuple[int, ...]) -> list[tuple[tuple[int, ...], str, float]]:
    """(path of source indices, field name, value) of every float field."""
    sources = getattr(noise, "sources", None)
    if isinstance(sources, tuple):
        return [leaf for i, s in enumerate(sources) for leaf in noise_leaves(s, (*path, i))]
    if not dataclasses.is_dataclass(noise):
        raise OdokitInputError(
            f"Expected the noise to be a dataclass of float fields, got {type(noise).__name__}"
        )
    out = []
    for f in dataclasses.fields(noise):
        value = getattr(noise, f.name)
        if isinstance(value, int | float) and not isinstance(value, bool):
            out.append((path, f.name, float(value)))
    return out


def _replaced(noise: Any, path: tuple[int, ...], values: dict[str, float]) -> Any:
    if path:
        sources = list(noise.sources)
        sources[path[0]] = _replaced(sources[path[0]], path[1:], values)
        return dataclasses.replace(noise, sources=tuple(sources))
    return dataclasses.replace(noise, **values)


@dataclass(frozen=True)
class NoiseTerms:
    """The noise's fields (``names``; a field of a sum of noises prefixed with its class
    when two sources share a name), their values, and ``power``: a field's covariance is
    proportional to ``value ** power`` (2 or 1); ``v = value ** power`` is the term's
    variance parameter."""

    template: DriveNoise
    names: tuple[str, ...]
    values: FloatArray
    power: tuple[int, ...]
    paths: tuple[tuple[tuple[int, ...], str], ...]

    def build(self, values: FloatArray) -> DriveNoise:
        """The noise with every field set to ``values`` (field units)."""
        by_source: dict[tuple[int, ...], dict[str, float]] = {}
        for (path, field), v in zip(self.paths, values, strict=True):
            by_source.setdefault(path, {})[field] = float(v)
        noise: Any = self.template
        for path, fields in by_source.items():  # one replacement (and check) per source
            noise = _replaced(noise, path, fields)
        return noise  # type: ignore[no-any-return]

    def alone(self, j: int, value: float) -> DriveNoise:
        """The noise with field ``j`` at ``value`` and every other field at 0."""
        v = np.zeros(len(self.names))
        v[j] = value
        return self.build(v)

    def probe(self, j: int) -> float:
        """A positive value of field ``j`` to compute its unit covariance at."""
        return float(self.values[j]) if self.values[j] > 0 else _PROBE_SCALE

    def to_variance(self, values: FloatArray) -> FloatArray:
        out: FloatArray = np.asarray(values, float) ** np.asarray(self.power)
        return out

    def to_field(self, v: FloatArray) -> FloatArray:
        p = np.asarray(self.power)
        return np.where(p == 2, np.sqrt(np.maximum(v, 0.0)), np.maximum(v, 0.0))


def _power(cov1: FloatArray, cov2: FloatArray, name: str) -> int:
    a, b = float(np.abs(cov1).sum()), float(np.abs(cov2).sum())
    if a == 0.0:
        return 2  # the field moves nothing here; the identifiability check says so
    for p in (2, 1):
        if np.allclose(cov2, 2.0**p * cov1, rtol=_RTOL, atol=_RTOL * b):
            return p
    raise OdokitInputError(
        f"Expected the covariance of noise field {name} to be proportional to its square "
        f"or to itself (doubling it multiplied the covariance by {b / a:.4g}, not 4 or 2)"
    )


def noise_terms(
    noise: DriveNoise, drive: Drive, readings: FloatArray, dt: FloatArray | None
) -> NoiseTerms:
    """The terms of ``noise`` (module docstring), checked on ``readings`` of ``drive``."""
    if not isinstance(noise, DriveNoise):
        raise OdokitInputError(f"Expected the noise to be a DriveNoise, got {type(noise).__name__}")
    leaves = noise_leaves(noise, ())
    if not leaves:
        raise OdokitInputError(f"Expected the noise {type(noise).__name__} to have float fields")
    short = [name for _, name, _ in leaves]
    names = []
    for path, name, _ in leaves:
        owner: Any = noise
        for i in path:
            owner = owner.sources[i]
        names.append(f"{type(owner).__name__}.{name}" if short.count(name) > 1 else name)
    values = np.array([v for _, _, v in leaves])
    if np.any(values < 0) or not np.all(np.isfinite(values)):
        raise OdokitInputError(f"Expected every noise field >= 0 and finite, got {values.tolist()}")
    terms = NoiseTerms(noise, tuple(names), values, (), tuple((p, n) for p, n, _ in leaves))
    powers, total = [], np.zeros((readings.shape[0], 3, 3))
    for j, name in enumerate(names):
        s = terms.probe(j)
        c1 = motion_covariance(drive, terms.alone(j, s), readings, dt)
        c2 = motion_covariance(drive, terms.alone(j, 2.0 * s), readings, dt)
        powers.append(_power(c1, c2, name))
        total += c1
    probes = np.array([terms.probe(j) for j in range(len(names))])
    both = motion_covariance(drive, terms.build(probes), readings, dt)
    if not np.allclose(both, total, rtol=_RTOL, atol=_RTOL * float(np.abs(total).max() or 1.0)):
        raise OdokitInputError(
            f"Expected the fields of {type(noise).__name__} to add their covariances "
            "(independent sources), got a covariance that is not their sum"
        )
    return dataclasses.replace(terms, power=tuple(powers))
