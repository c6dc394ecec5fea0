"""Scale cues and their fusion: several independent estimates of metres per reconstruction unit.

Each cue module (``doors``, ``ceiling``, ``markers``, ``geo``, ``known``) returns a ``ScaleCue``: its
factor (metres per sfm unit), its relative standard error, and what it measured (each door, each
marker). ``fuse`` combines the cues that agree:

* in log scale (a scale error is a ratio), weighted by inverse variance;
* a chi-square test over the cues (at ``OrientOptions.scale_outlier_alpha``): while the cues
  disagree beyond their errors, the one with the largest normalised residual is dropped and named;
  with two cues that is the less precise one, which is the only defensible pick;
* what is left may still scatter more than its errors say (a Birge ratio above 1): the fused error
  is then widened by that ratio, so it never claims more agreement than the cues show;
* no error reported, a cue's or the fused one, is below ``OrientOptions.min_scale_uncertainty``:
  a cue's own error counts what it measured, not the calibration, the renderer or the lens it rests
  on (the metric poses of a capture app claimed 0.07 % on the bench and were 0.15 % off).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

#: Cue names, as they appear in bim.json's ``source.scale`` (``method`` is the one used, or ``fused``).
CUE_NAMES = ("given", "door_height", "ceiling_height", "marker", "gps", "metric_poses", "known_length",
             "known_distance")


def chi2_quantile(p: float, dof: float) -> float:
    """The chi-square quantile of probability ``p`` with ``dof`` degrees of freedom: what
    ``scipy.stats.chi2.ppf`` computes, to the bit (it is its own formula), without importing
    ``scipy.stats``, which took a second of a 25 s run on 2 cores."""
    from scipy.special import gammaincinv

    return float(2.0 * gammaincinv(dof / 2.0, p))


@dataclass(frozen=True)
class ScaleCue:
    """One estimate of the scale: ``factor`` metres per sfm unit, one standard error relative to it."""

    name: str
    factor: float
    relative_uncertainty: float
    detail: dict = field(default_factory=dict)
    """What was measured (plain JSON data): each door's height, each marker's edge, ..."""
    used: bool = True
    note: str = ""
    """Why the cue was dropped from the fusion, or what limits it."""

    def to_dict(self) -> dict:
        out = {"name": self.name, "factor": float(self.factor),
               "relative_uncertainty": float(self.relative_uncertainty), "used": self.used}
        if self.note:
            out["note"] = self.note
        if self.detail:
            out["detail"] = self.detail
        return out

    @staticmethod
    def from_dict(d: dict) -> "ScaleCue":
        return ScaleCue(str(d["name"]), float(d["factor"]), float(d["relative_uncertainty"]),
                        dict(d.get("detail", {})), bool(d.get("used", True)), str(d.get("note", "")))

    def describe(self) -> str:
        return f"{self.name.replace('_', ' ')} {self.factor:.6g} m/unit +-{100 * self.relative_uncertainty:.2g} %"


@dataclass(frozen=True)
class Fusion:
    """The fused scale: factor, relative standard error, every cue (``used`` says which count)."""

    factor: float
    relative_uncertainty: float
    cues: tuple[ScaleCue, ...]
    messages: tuple[str, ...] = ()
    """One line per disagreement and per cue dropped, for the report and the terminal."""
    birge_ratio: float = 1.0
    """sqrt(chi^2 / dof) of the cues kept; the fused error was widened by it when above 1."""

    @property
    def method(self) -> str:
        used = [c for c in self.cues if c.used]
        return used[0].name if len(used) == 1 else "fused"


def fuse(cues: list[ScaleCue], alpha: float = 0.01, min_uncertainty: float = 0.001) -> Fusion:
    """Combine the cues (see the module docstring). ``cues`` must hold at least one usable cue.

    A cue with ``relative_uncertainty`` 0 (a scale given by the user) is taken as exact: it alone is
    used and the others are kept for the record.
    """
    cues = [replace(c, relative_uncertainty=max(c.relative_uncertainty, min_uncertainty))
            if 0 < c.relative_uncertainty < min_uncertainty else c for c in cues]
    live = [c for c in cues if c.used and c.factor > 0 and math.isfinite(c.factor)]
    if not live:
        raise ValueError("fuse: no usable scale cue")
    exact = [c for c in live if c.relative_uncertainty <= 0]
    if exact:
        keep = exact[0]
        out = [c if c is keep else replace(c, used=False, note=c.note or "a given scale overrides it")
               for c in cues]
        return Fusion(keep.factor, 0.0, tuple(out))
    messages: list[str] = []
    dropped: dict[int, str] = {}
    index = {id(c): i for i, c in enumerate(cues)}
    while True:
        mean, sigma, residuals = _weighted(live)
        dof = len(live) - 1
        chi_square = sum(r * r for r in residuals)
        if dof < 1 or chi_square <= chi2_quantile(1.0 - alpha, dof):
            break
        worst = max(range(len(live)), key=lambda i: abs(residuals[i]))
        others = [c for i, c in enumerate(live) if i != worst]
        apart = abs(math.exp(math.log(live[worst].factor) - _weighted(others)[0]) - 1.0)
        line = (", ".join(c.describe() for c in live) + f": {100 * apart:.1f} % apart, "
                f"{live[worst].name.replace('_', ' ')} dropped")
        messages.append(line)
        dropped[index[id(live[worst])]] = f"disagrees with {', '.join(c.name for c in others)} ({100 * apart:.1f} %)"
        live = others
    birge = math.sqrt(chi_square / dof) if dof >= 1 else 1.0
    sigma *= max(1.0, birge)
    out = [replace(c, used=False, note=dropped[i]) if i in dropped else c for i, c in enumerate(cues)]
    return Fusion(math.exp(mean), max(sigma, min_uncertainty), tuple(out), tuple(messages), birge)


def _weighted(cues: list[ScaleCue]) -> tuple[float, float, list[float]]:
    """Inverse-variance mean of ln(factor), its standard error, and each cue's normalised residual."""
    w = [1.0 / c.relative_uncertainty ** 2 for c in cues]
    x = [math.log(c.factor) for c in cues]
    mean = sum(wi * xi for wi, xi in zip(w, x)) / sum(w)
    sigma = math.sqrt(1.0 / sum(w))
    return mean, sigma, [(xi - mean) / c.relative_uncertainty for xi, c in zip(x, cues)]
