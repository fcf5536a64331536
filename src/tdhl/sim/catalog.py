"""Object catalog: materials and graspable objects read from a YAML file.

The catalog is pure data (no PyBullet): the scene builder turns each :class:`PartSpec`
into collision and visual shapes. All lengths are metres, masses kilograms, forces
newtons; every part's ``offset`` is its centroid in the object frame.

Shape conventions (object frame, z up, matching PyBullet where PyBullet has the shape):

* ``box``: ``size = (x, y, z)`` full extents, centred on the offset.
* ``cylinder``: ``(radius, height)``, axis along z, centred on the offset.
* ``sphere``: ``(radius,)``.
* ``capsule``: ``(radius, length)``, axis along z; ``length`` is the cylindrical
  section between the two hemispherical caps (PyBullet's convention), so the
  overall height is ``length + 2 * radius``.
* ``cone``: ``(radius, height)``, axis along z, base down; the offset is the
  centroid, so the base lies at ``z = -height / 4`` and the apex at
  ``z = +3 * height / 4``.
* ``prism``: ``(side, length)``, an equilateral triangle of side ``side`` in the x-z
  plane extruded along y by ``length``; one rectangular face down at ``z = -h / 3``
  and the apex edge at ``z = +2 h / 3`` (``h = sqrt(3) / 2 * side``), centroid on the
  offset.
* ``mesh``: ``size = (sx, sy, sz)`` scale factors applied to the OBJ vertices (metres);
  the solid is the convex hull of the scaled vertices. In YAML a mesh part may give
  ``scale`` instead of ``size`` (either a number or three numbers; default 1).

Errors in a catalog file raise :class:`CatalogError` whose message names the file,
the object (or material) and the field. Every number must lie in a physical range (the
constants ``FRICTION`` … ``MASS_KG`` below say why each): material properties, each part
dimension (2 mm–0.25 m), and the whole object, which must fit the gripper's 85 mm stroke
where a top grasp closes on it and weigh 5 g to what the arm and a grip can hold
(:func:`max_holdable_mass_kg`).
"""

from __future__ import annotations

import difflib
import functools
import math
import os
import re
import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

from tdhl.limits import Range
from tdhl.sim.ur5e import (
    GRIP_FORCE_MAX_N,
    GRIP_FORCE_MIN_N,
    GRIPPER_MASS_KG,
    GRIPPER_STROKE_M,
    PAYLOAD_KG,
)

__all__ = [
    "MATERIAL_CLASSES",
    "SHAPES",
    "Catalog",
    "CatalogError",
    "Material",
    "ObjectSpec",
    "PartSpec",
    "default_catalog_path",
    "load_catalog",
    "max_holdable_mass_kg",
    "read_obj_vertices",
]

SHAPES: tuple[str, ...] = ("box", "cylinder", "sphere", "capsule", "cone", "prism", "mesh")
"""Every shape a part may have."""

MATERIAL_CLASSES: tuple[str, ...] = (
    "metal",
    "plastic",
    "rubber",
    "glass",
    "ceramic",
    "leather",
    "wood",
)
"""Every value a material's ``class`` may take."""

SIZE_FIELDS: Mapping[str, tuple[str, ...]] = types.MappingProxyType(
    {
        "box": ("x", "y", "z"),
        "cylinder": ("radius", "height"),
        "sphere": ("radius",),
        "capsule": ("radius", "length"),
        "cone": ("radius", "height"),
        "prism": ("side", "length"),
        "mesh": ("sx", "sy", "sz"),
    }
)
"""What each entry of ``size`` means, per shape (also fixes how many entries it takes)."""

_MATERIAL_REQUIRED: tuple[str, ...] = (
    "friction",
    "density",
    "effusivity",
    "temperature_c",
    "roughness_um",
    "texture_period_mm",
    "stiffness",
    "max_force_n",
    "class",
)
_MATERIAL_OPTIONAL: tuple[str, ...] = ("restitution",)
_PART_KEYS: tuple[str, ...] = ("shape", "size", "scale", "material", "offset", "mesh")
_OBJECT_KEYS: tuple[str, ...] = ("name", "tags", "parts", *_PART_KEYS)
_TOP_KEYS: tuple[str, ...] = ("materials", "objects")


# --------------------------------------------------------------------------- physical ranges
# What a catalog entry may say, from physics and the hardware (a UR5e with a 2F-85-like gripper,
# tdhl.sim.ur5e). Every value of the shipped catalog lies well inside; a refusal names the file,
# the entry, the field, the value and the range.

FRICTION = Range(0.0, 2.0, "")
"""Coulomb μ against the pad. 0 is frictionless (an object only such parts touch cannot be held:
see the mass bound); soft rubber on clean smooth surfaces reaches about 2, beyond which Coulomb
friction no longer describes the contact (it is adhesion)."""
DENSITY_KG_M3 = Range(10.0, 22600.0, "kg/m^3")
"""From expanded-polystyrene packaging foam (10–30 kg/m³; lighter solids are aerogels) to osmium
(22,590 kg/m³, the densest element)."""
EFFUSIVITY = Range(20.0, 65000.0, "W s^0.5/(m^2 K)")
"""sqrt(k·ρ·c): from polystyrene foam (≈ 30) to diamond (≈ 62,700; copper, the highest metal
the pad meets, ≈ 37,100)."""
TEMPERATURE_C = Range(-30.0, 100.0, "°C")
"""Surface temperature: −30 °C is the rated minimum of thin-film (FSR-type) force sensors and
below freezer goods (−18 °C); 100 °C is boiling water (a hot mug). Colder or hotter objects
are outside what a tactile pad's silicone skin and film sensors are rated to touch."""
ROUGHNESS_UM = Range(0.0, 100.0, "µm")
"""Ra: from an optical polish (≈ 0.01 µm) to the roughest cast or flame-cut finishes (≈ 50 µm);
beyond 100 µm the relief is shape, not roughness."""
TEXTURE_PERIOD_MM = Range(0.01, 10.0, "mm")
"""Lay spacing: at the 5 mm/s slip speed the tasks count, a 0.01 mm period vibrates at 500 Hz,
the Nyquist limit of the 1 kHz vibration channel (finer lays alias); above 10 mm (half the 20 mm
pad) a ridge is a shape feature, not a texture."""
STIFFNESS_N_M = Range(1e2, 1e9, "N/m")
"""Contact stiffness seen by the pad: from soft foam (≈ 1e2 N/m) to hardened steel on a small
contact (≈ 1e9 N/m)."""
MAX_FORCE_N = Range(GRIP_FORCE_MIN_N, math.inf, "N")
"""Damage force: at least the gripper's 3 N minimum grip, else every grasp crushes the object.
No upper bound (above the 235 N maximum grip the object simply cannot be crushed)."""
RESTITUTION = Range(0.0, 1.0, "")
"""Coefficient of restitution: 0 (plastic impact) to 1 (elastic)."""

LENGTH_M = Range(0.002, 0.25, "m")
"""Every length of a part (box sides, heights, lengths, a mesh's scaled extents). 2 mm: about 3
taxels of the array's 0.625 mm pitch, and 13 physics steps of fingers closing at their 0.15 m/s
top speed (0.15 mm per 1 kHz step: a 0.1 mm part is crossed within one step and tunnels).
0.25 m: the TCP rises to 0.50 m and the tasks approach 0.10 m above an object and lift it
0.15 m, so 0.25 m is the tallest object they can reach over and carry, whichever side it rests
on."""
RADIUS_M = Range(LENGTH_M.lo / 2, LENGTH_M.hi / 2, "m")
"""Radii: half of :data:`LENGTH_M` (the diameter is the length)."""
MASS_KG = Range(0.001, PAYLOAD_KG - GRIPPER_MASS_KG, "kg")
"""An object's mass (density × volume). 1 g: a tenth of a pad's 10 g, below the lightest body the
tasks hold (SlipperyVibration's thin glass shells, 3–7 g, grasped and carried in its tests and
runs); a 0.1 g body between the 80 g fingers is a mass ratio the solver does not resolve. The
top is the UR5e's 5 kg payload less the 0.925 kg gripper; a lower top applies where friction
limits it (:func:`max_holdable_mass_kg`)."""
GRAVITY_M_S2 = 9.81


def max_holdable_mass_kg(parts: Sequence[PartSpec]) -> tuple[float, float, float]:
    """(mass, μ, grip) of the heaviest object a two-pad grip can hold by one of ``parts``.

    Two pads pressing with F hold a weight up to 2·μ·F; F is at most the gripper's 235 N and at
    most the part's damage force (a harder grip crushes it). The best part is taken: the check
    must not refuse an object that one grasp could hold.
    """
    best = (0.0, 0.0, 0.0)
    for part in parts:
        grip = min(GRIP_FORCE_MAX_N, part.material.max_force_n)
        mass = 2.0 * part.material.friction * grip / GRAVITY_M_S2
        if mass > best[0]:
            best = (mass, part.material.friction, grip)
    return best


class CatalogError(ValueError):
    """A catalog file, entry or lookup is invalid; the message says where and why."""


class _FieldError(CatalogError):
    """A bad field inside one material or part; the loader adds the file and entry."""

    def __init__(self, field_name: str, reason: str, entry: str = "") -> None:
        super().__init__(f"{entry + ': ' if entry else ''}field {field_name!r}: {reason}")
        self.field_name = field_name
        self.reason = reason


# --------------------------------------------------------------------------- data


def _check_range(
    name: str,
    value: float,
    low: float,
    high: float | None = None,
    *,
    low_open: bool = False,
    unit: str = "",
    label: str = "",
) -> None:
    """Raise :class:`_FieldError` unless ``value`` is finite and within the bounds; the reason
    reads ``"[label ]must be in [low, high] unit, got value"``."""
    what = f"{label} " if label else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _FieldError(name, f"{what}must be a finite number, got {value!r}")
    below = value <= low if low_open else value < low
    above = high is not None and value > high
    if below or above:
        if high is None or math.isinf(high):
            bound = f"> {low:g}" if low_open else f">= {low:g}"
        else:
            bound = f"in {'(' if low_open else '['}{low:g}, {high:g}]"
        units = f" {unit}" if unit else ""
        raise _FieldError(name, f"{what}must be {bound}{units}, got {value:g}")


def _check_in(name: str, value: float, bounds: Range, label: str = "") -> None:
    """:func:`_check_range` against a closed :class:`~tdhl.limits.Range`."""
    _check_range(name, value, bounds.lo, bounds.hi, unit=bounds.unit, label=label)


@dataclass(frozen=True)
class Material:
    """Physical and tactile properties of one material (against the gripper pad)."""

    name: str
    """Key of the material in the catalog's ``materials`` mapping."""
    friction: float
    """Lateral Coulomb friction coefficient against the rubber-like pad, in [0, 2]."""
    density: float
    """Density, kg/m^3 (> 0)."""
    effusivity: float
    """Thermal effusivity sqrt(k rho c), W s^0.5 / (m^2 K) (> 0)."""
    temperature_c: float
    """Initial surface temperature, degrees Celsius."""
    roughness_um: float
    """Surface roughness Ra, micrometres (>= 0); drives vibration amplitude."""
    texture_period_mm: float
    """Spatial period of the surface texture, mm (> 0); f = v_slip / period."""
    stiffness: float
    """Contact stiffness, N/m (> 0)."""
    max_force_n: float
    """Grip force above which the object counts as damaged, N (> 0)."""
    material_class: str
    """Coarse class, one of :data:`MATERIAL_CLASSES` (YAML key ``class``)."""
    restitution: float = 0.0
    """Coefficient of restitution, in [0, 1]."""

    def __post_init__(self) -> None:
        try:
            self._validate()
        except _FieldError as exc:
            raise _FieldError(exc.field_name, exc.reason, f"material {self.name!r}") from None

    def _validate(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise _FieldError("name", f"must be a non-empty string, got {self.name!r}")
        # The physical ranges above (FRICTION ... RESTITUTION) say why each bound.
        _check_in("friction", self.friction, FRICTION)
        _check_in("density", self.density, DENSITY_KG_M3)
        _check_in("effusivity", self.effusivity, EFFUSIVITY)
        _check_in("temperature_c", self.temperature_c, TEMPERATURE_C)
        _check_in("roughness_um", self.roughness_um, ROUGHNESS_UM)
        _check_in("texture_period_mm", self.texture_period_mm, TEXTURE_PERIOD_MM)
        _check_in("stiffness", self.stiffness, STIFFNESS_N_M)
        _check_in("max_force_n", self.max_force_n, MAX_FORCE_N)
        _check_in("restitution", self.restitution, RESTITUTION)
        if self.material_class not in MATERIAL_CLASSES:
            raise _FieldError(
                "class",
                f"unknown material class {self.material_class!r}; "
                f"known classes: {', '.join(MATERIAL_CLASSES)}",
            )


@dataclass(frozen=True)
class PartSpec:
    """One rigid, single-material piece of an object (see the module doc for shapes)."""

    shape: str
    """One of :data:`SHAPES`."""
    size: tuple[float, ...]
    """Shape dimensions in metres (mesh: scale factors), see :data:`SIZE_FIELDS`."""
    material: Material
    """The part's material."""
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Part centroid in the object frame, metres."""
    mesh: Path | None = None
    """Absolute path of the OBJ file (mesh shape only)."""

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise _FieldError(
                "shape", f"unknown shape {self.shape!r}; known shapes: {', '.join(SHAPES)}"
            )
        names = SIZE_FIELDS[self.shape]
        if len(self.size) != len(names):
            raise _FieldError(
                "size",
                f"shape {self.shape!r} takes {len(names)} entries ({', '.join(names)}), "
                f"got {len(self.size)}: {list(self.size)}",
            )
        if not all(math.isfinite(v) and v > 0.0 for v in self.size):
            raise _FieldError("size", f"must be positive, got {list(self.size)}")
        if len(self.offset) != 3 or not all(math.isfinite(v) for v in self.offset):
            raise _FieldError("offset", f"must be 3 finite numbers, got {list(self.offset)}")
        if self.shape == "mesh":
            if self.mesh is None:
                raise _FieldError("mesh", "shape 'mesh' needs a 'mesh' file (OBJ)")
            if not Path(self.mesh).is_file():
                raise _FieldError("mesh", f"mesh file not found: {self.mesh}")
        elif self.mesh is not None:
            raise _FieldError("mesh", f"only for shape 'mesh', not {self.shape!r}")
        # Every dimension within what the gripper and the workspace handle (LENGTH_M, RADIUS_M).
        if self.shape == "mesh":
            low, high = self.aabb()
            for axis, lo_v, hi_v in zip("xyz", low, high, strict=True):
                _check_in("size", hi_v - lo_v, LENGTH_M, f"mesh extent along {axis} (OBJ × scale)")
        else:
            for entry, v in zip(SIZE_FIELDS[self.shape], self.size, strict=True):
                _check_in("size", v, RADIUS_M if entry == "radius" else LENGTH_M, entry)

    def mesh_vertices(self) -> NDArray[np.float64]:
        """Scaled OBJ vertices relative to the part centre, metres (mesh shape only)."""
        if self.mesh is None:
            raise CatalogError(f"part of shape {self.shape!r} has no mesh")
        return np.asarray(read_obj_vertices(self.mesh) * np.asarray(self.size), dtype=np.float64)

    def volume_m3(self) -> float:
        """Solid volume, m^3 (analytic for primitives, convex hull for meshes)."""
        s = self.size
        if self.shape == "box":
            return s[0] * s[1] * s[2]
        if self.shape == "cylinder":
            return math.pi * s[0] ** 2 * s[1]
        if self.shape == "sphere":
            return 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.shape == "capsule":
            return math.pi * s[0] ** 2 * s[1] + 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.shape == "cone":
            return math.pi * s[0] ** 2 * s[1] / 3.0
        if self.shape == "prism":
            return math.sqrt(3.0) / 4.0 * s[0] ** 2 * s[1]
        return float(ConvexHull(self.mesh_vertices()).volume)

    def mass_kg(self) -> float:
        """Mass at the material's density, kg."""
        return self.material.density * self.volume_m3()

    def aabb(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Axis-aligned bounds ``(low, high)`` in the object frame, metres."""
        s = self.size
        if self.shape == "box":
            low = np.array([-s[0], -s[1], -s[2]]) / 2.0
            high = -low
        elif self.shape == "cylinder":
            low = np.array([-s[0], -s[0], -s[1] / 2.0])
            high = -low
        elif self.shape == "sphere":
            low = np.full(3, -s[0])
            high = -low
        elif self.shape == "capsule":
            low = np.array([-s[0], -s[0], -(s[1] / 2.0 + s[0])])
            high = -low
        elif self.shape == "cone":
            low = np.array([-s[0], -s[0], -s[1] / 4.0])
            high = np.array([s[0], s[0], 0.75 * s[1]])
        elif self.shape == "prism":
            tri_h = math.sqrt(3.0) / 2.0 * s[0]
            low = np.array([-s[0] / 2.0, -s[1] / 2.0, -tri_h / 3.0])
            high = np.array([s[0] / 2.0, s[1] / 2.0, 2.0 * tri_h / 3.0])
        else:
            vertices = self.mesh_vertices()
            low, high = vertices.min(axis=0), vertices.max(axis=0)
        off = np.asarray(self.offset, dtype=np.float64)
        lo = low + off
        hi = high + off
        return (
            (float(lo[0]), float(lo[1]), float(lo[2])),
            (float(hi[0]), float(hi[1]), float(hi[2])),
        )


@dataclass(frozen=True)
class ObjectSpec:
    """A graspable object: one or more rigid parts fixed together."""

    name: str
    """Unique name in the catalog."""
    tags: tuple[str, ...]
    """Set tags (``train``, ``unseen``, ``stress``, ``task:<name>``, class, shape ...)."""
    parts: tuple[PartSpec, ...]
    """The parts; one for a single-material object."""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise _FieldError("name", f"must be a non-empty string, got {self.name!r}")
        if not self.tags:
            raise _FieldError("tags", "must be a non-empty list of strings")
        if not self.parts:
            raise _FieldError("parts", "must hold at least one part")
        self._check_graspable()

    def _check_graspable(self) -> None:
        """The whole object against the gripper: fits the workspace (:data:`LENGTH_M`), fits
        between the fingers (the 85 mm stroke) and weighs what the arm and a grip can hold."""
        where = "size" if len(self.parts) == 1 else "parts"
        low, high = self.aabb()
        extents = [h - lo for lo, h in zip(low, high, strict=True)]
        if max(extents) > LENGTH_M.hi:
            shown = " × ".join(f"{e:g}" for e in extents)
            raise _FieldError(
                where,
                f"the object's extent {shown} m exceeds {LENGTH_M.hi:g} m (the tallest object "
                "the tasks can reach over and lift within the 0.50 m workspace)",
            )
        # A top grasp closes across the narrower horizontal extent of the resting object; every
        # shape but a lone mesh rests in its catalog frame (a lone capsule on its side, which
        # keeps that extent), a lone mesh on its largest facet: there any axis may end up across.
        lone_mesh = len(self.parts) == 1 and self.parts[0].shape == "mesh"
        grasp = min(extents) if lone_mesh else min(extents[0], extents[1])
        if grasp > GRIPPER_STROKE_M:
            raise _FieldError(
                where,
                f"the object is {grasp:g} m across where a top grasp closes on it, wider than "
                f"the gripper's {GRIPPER_STROKE_M:g} m stroke (accepted: {LENGTH_M.lo:g}–"
                f"{GRIPPER_STROKE_M:g} m)",
            )
        mass = self.mass_kg()
        holdable, mu, grip = max_holdable_mass_kg(self.parts)
        top = min(MASS_KG.hi, holdable)
        if not MASS_KG.lo <= mass <= top:
            if mass < MASS_KG.lo:
                why = "below 1 g, too light beside the 80 g fingers for PyBullet's solver"
            elif top == MASS_KG.hi:
                why = f"the UR5e's {PAYLOAD_KG:g} kg payload less the {GRIPPER_MASS_KG:g} kg tool"
            else:
                why = f"the most a grip holds: 2·μ·F/g with μ = {mu:g}, F = {grip:g} N"
            raise _FieldError(
                where,
                f"mass {mass:g} kg (density × volume) is outside {MASS_KG.lo:g}–{top:.4g} kg "
                f"({why})",
            )

    def mass_kg(self) -> float:
        """Total mass, kg."""
        return sum(part.mass_kg() for part in self.parts)

    def material_classes(self) -> tuple[str, ...]:
        """Distinct material classes, in part order."""
        return tuple(dict.fromkeys(part.material.material_class for part in self.parts))

    @property
    def material(self) -> Material:
        """Material of the heaviest part (the first part on ties)."""
        masses = [part.mass_kg() for part in self.parts]
        return self.parts[masses.index(max(masses))].material

    def aabb(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Axis-aligned bounds ``(low, high)`` of all parts in the object frame, metres."""
        boxes = [part.aabb() for part in self.parts]
        low = np.min([b[0] for b in boxes], axis=0)
        high = np.max([b[1] for b in boxes], axis=0)
        return (
            (float(low[0]), float(low[1]), float(low[2])),
            (float(high[0]), float(high[1]), float(high[2])),
        )


@dataclass(frozen=True)
class Catalog:
    """All materials and objects of one catalog file."""

    path: Path
    """The YAML file it was read from."""
    materials: Mapping[str, Material] = field(hash=False)
    """Materials by name (read-only)."""
    objects: tuple[ObjectSpec, ...]
    """Objects in file order."""

    def names(self) -> tuple[str, ...]:
        """Object names, in file order."""
        return tuple(obj.name for obj in self.objects)

    def tags(self) -> tuple[str, ...]:
        """Every tag used by some object, sorted."""
        return tuple(sorted({tag for obj in self.objects for tag in obj.tags}))

    def get(self, name: str) -> ObjectSpec:
        """The object called ``name``; :class:`CatalogError` if there is none."""
        for obj in self.objects:
            if obj.name == name:
                return obj
        names = self.names()
        close = difflib.get_close_matches(name, names, n=3)
        hint = f"did you mean {', '.join(map(repr, close))}? " if close else ""
        shown = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
        raise CatalogError(
            f"{self.path}: unknown object {name!r}; {hint}known objects ({len(names)}): {shown}"
        )

    def select(self, tag: str) -> tuple[ObjectSpec, ...]:
        """Objects carrying ``tag``, in file order; :class:`CatalogError` if no object has it."""
        chosen = tuple(obj for obj in self.objects if tag in obj.tags)
        if not chosen:
            raise CatalogError(
                f"{self.path}: unknown tag {tag!r}; known tags: {', '.join(self.tags())}"
            )
        return chosen


# --------------------------------------------------------------------------- meshes


@functools.lru_cache(maxsize=64)
def _read_obj_cached(path: str, mtime_ns: int, size: int) -> NDArray[np.float64]:
    del mtime_ns, size  # only part of the cache key, so an edited file is re-read
    vertices: list[tuple[float, float, float]] = []
    with open(path, encoding="utf-8") as handle:
        for line_no, line in enumerate(handle, start=1):
            words = line.split()
            if not words or words[0] != "v":
                continue
            try:
                x, y, z = (float(w) for w in words[1:4])
            except ValueError:
                raise CatalogError(f"{path}: line {line_no}: bad vertex {line.strip()!r}") from None
            if not all(math.isfinite(v) for v in (x, y, z)):
                raise CatalogError(f"{path}: line {line_no}: non-finite vertex")
            vertices.append((x, y, z))
    array = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    if len(array) < 4:
        raise CatalogError(f"{path}: needs at least 4 vertices ('v x y z'), got {len(array)}")
    try:
        ConvexHull(array)
    except QhullError:
        raise CatalogError(f"{path}: vertices are flat or degenerate (no 3-D hull)") from None
    array.setflags(write=False)
    return array


def read_obj_vertices(path: str | os.PathLike[str]) -> NDArray[np.float64]:
    """Vertices of a Wavefront OBJ file as a read-only ``(n, 3)`` array (file units).

    Raises :class:`CatalogError` if the file is missing, has a bad vertex line, or its
    vertices do not span a 3-D convex hull.
    """
    resolved = Path(path).resolve()
    try:
        stat = resolved.stat()
    except OSError:
        raise CatalogError(f"{resolved}: mesh file not found") from None
    return _read_obj_cached(str(resolved), stat.st_mtime_ns, stat.st_size)


# --------------------------------------------------------------------------- YAML


class _Loader(yaml.SafeLoader):
    """Safe loader that rejects duplicate keys and reads ``1e5`` as a float."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    loader.flatten_mapping(node)
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            duplicate = key in seen
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, f"unhashable key {key!r}", key_node.start_mark
            ) from None
        if duplicate:
            raise yaml.constructor.ConstructorError(
                "while reading a mapping",
                node.start_mark,
                f"duplicate key {key!r}",
                key_node.start_mark,
            )
        seen.add(key)
    return loader.construct_mapping(node, deep=True)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# YAML 1.1 (PyYAML) reads "1e5" and "5.0e6" (no dot, or no exponent sign) as strings; a
# catalog author means numbers.
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def default_catalog_path() -> Path:
    """Path of the catalog shipped with the package (``tdhl/assets/objects.yaml``)."""
    return Path(__file__).resolve().parent.parent / "assets" / "objects.yaml"


UNSEEN_MATERIALS_TAG = "unseen_materials"
"""The tag of the objects of :func:`unseen_materials_catalog_path`'s catalog."""


def unseen_materials_catalog_path() -> Path:
    """Path of the generalisation catalog of materials the shipped catalog does not have
    (``tdhl/assets/unseen_materials.yaml``: metals, plastics, rubbers and woods, in the training
    set's shapes; the ``unseen_materials`` scenario, docs/design.md §6.2)."""
    return default_catalog_path().with_name("unseen_materials.yaml")


class _Context:
    """Formats error messages for one entry of one file."""

    def __init__(self, where: str, entry: str) -> None:
        self.where = where
        self.entry = entry

    def error(self, field_name: str, reason: str) -> CatalogError:
        return CatalogError(f"{self.where}: {self.entry}: field {field_name!r}: {reason}")


def _number(ctx: _Context, field_name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.error(field_name, f"must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ctx.error(field_name, f"must be a finite number, got {value!r}")
    return number


def _numbers(ctx: _Context, field_name: str, value: object) -> tuple[float, ...]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ctx.error(field_name, f"must be a list of numbers, got {value!r}")
    return tuple(_number(ctx, field_name, v) for v in value)


def _check_keys(ctx: _Context, entry: Mapping[Any, Any], allowed: Sequence[str]) -> None:
    for key in entry:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ctx.error(str(key), f"unknown key{hint}; allowed keys: {', '.join(allowed)}")


def _parse_material(where: str, name: object, entry: object) -> Material:
    if not isinstance(name, str) or not name:
        raise CatalogError(f"{where}: field 'materials': names must be strings, got {name!r}")
    ctx = _Context(where, f"material {name!r}")
    if not isinstance(entry, dict):
        raise ctx.error("materials", f"must be a mapping of fields, got {entry!r}")
    _check_keys(ctx, entry, _MATERIAL_REQUIRED + _MATERIAL_OPTIONAL)
    for key in _MATERIAL_REQUIRED:
        if key not in entry:
            raise ctx.error(key, "missing required field")
    material_class = entry["class"]
    if not isinstance(material_class, str):
        raise ctx.error("class", f"must be a string, got {material_class!r}")
    values = {
        key: _number(ctx, key, entry[key])
        for key in (*_MATERIAL_REQUIRED, *_MATERIAL_OPTIONAL)
        if key != "class" and key in entry
    }
    try:
        return Material(name=name, material_class=material_class, **values)
    except _FieldError as exc:
        raise ctx.error(exc.field_name, exc.reason) from None


def _parse_part(
    ctx: _Context,
    prefix: str,
    entry: Mapping[str, Any],
    materials: Mapping[str, Material],
    folder: Path,
) -> PartSpec:
    def error(field_name: str, reason: str) -> CatalogError:
        return ctx.error(prefix + field_name, reason)

    def numbers(field_name: str) -> tuple[float, ...]:
        return _numbers(ctx, prefix + field_name, entry[field_name])

    if "shape" not in entry:
        raise error("shape", f"missing required field (one of {', '.join(SHAPES)})")
    shape = entry["shape"]
    if not isinstance(shape, str) or shape not in SHAPES:
        raise error("shape", f"unknown shape {shape!r}; known shapes: {', '.join(SHAPES)}")

    if "material" not in entry:
        raise error("material", "missing required field")
    material_name = entry["material"]
    if not isinstance(material_name, str) or material_name not in materials:
        close = difflib.get_close_matches(str(material_name), list(materials), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise error(
            "material",
            f"unknown material {material_name!r}{hint}; known materials: {', '.join(materials)}",
        )

    if shape == "mesh":
        if "size" in entry and "scale" in entry:
            raise error("scale", "give either 'size' or 'scale' for a mesh, not both")
        key = "scale" if "scale" in entry else "size"
        size = numbers(key) if key in entry else (1.0, 1.0, 1.0)
        if len(size) == 1:
            size = size * 3
    else:
        if "scale" in entry:
            raise error("scale", f"only for shape 'mesh', not {shape!r}; use 'size'")
        if "size" not in entry:
            fields = ", ".join(SIZE_FIELDS[shape])
            raise error("size", f"missing required field ({fields})")
        size = numbers("size")

    offset = numbers("offset") if "offset" in entry else (0.0, 0.0, 0.0)
    if len(offset) != 3:
        raise error("offset", f"must be 3 numbers (x, y, z), got {list(offset)}")

    mesh: Path | None = None
    if "mesh" in entry:
        if shape != "mesh":
            raise error("mesh", f"only for shape 'mesh', not {shape!r}")
        raw = entry["mesh"]
        if not isinstance(raw, str) or not raw:
            raise error("mesh", f"must be a file path, got {raw!r}")
        mesh = Path(raw).expanduser()
        if not mesh.is_absolute():
            mesh = folder / mesh
        mesh = mesh.resolve()
        if not mesh.is_file():
            raise error("mesh", f"mesh file not found: {mesh}")
        try:
            read_obj_vertices(mesh)
        except CatalogError as exc:
            raise error("mesh", f"cannot use mesh: {exc}") from None
    elif shape == "mesh":
        raise error("mesh", "missing required field for shape 'mesh' (path to an OBJ file)")

    try:
        return PartSpec(
            shape=shape,
            size=size,
            material=materials[material_name],
            offset=(offset[0], offset[1], offset[2]),
            mesh=mesh,
        )
    except _FieldError as exc:
        named = "scale" if exc.field_name == "size" and "scale" in entry else exc.field_name
        raise error(named, exc.reason) from None


def _parse_tags(ctx: _Context, entry: Mapping[str, Any]) -> tuple[str, ...]:
    if "tags" not in entry:
        raise ctx.error("tags", "missing required field (a non-empty list of strings)")
    raw = entry["tags"]
    if not isinstance(raw, list) or not raw:
        raise ctx.error("tags", f"must be a non-empty list of strings, got {raw!r}")
    for tag in raw:
        if not isinstance(tag, str) or not tag.strip():
            raise ctx.error("tags", f"every tag must be a non-empty string, got {tag!r}")
    return tuple(dict.fromkeys(raw))


def _parse_object(
    where: str,
    index: int,
    entry: object,
    materials: Mapping[str, Material],
    folder: Path,
) -> ObjectSpec:
    if not isinstance(entry, dict):
        raise CatalogError(
            f"{where}: object #{index}: must be a mapping with name, tags and shape or parts,"
            f" got {entry!r}"
        )
    name = entry.get("name")
    if not isinstance(name, str) or not name:
        raise CatalogError(
            f"{where}: object #{index}: field 'name': missing or not a non-empty string"
            f" (got {name!r})"
        )
    ctx = _Context(where, f"object {name!r}")
    _check_keys(ctx, entry, _OBJECT_KEYS)
    tags = _parse_tags(ctx, entry)

    if "parts" in entry:
        clash = [key for key in _PART_KEYS if key in entry]
        if clash:
            raise ctx.error(
                "parts",
                "give either top-level shape/size/material or a 'parts' list, not both"
                f" (also found {', '.join(map(repr, clash))})",
            )
        raw_parts = entry["parts"]
        if not isinstance(raw_parts, list) or not raw_parts:
            raise ctx.error("parts", f"must be a non-empty list of parts, got {raw_parts!r}")
        parts = []
        for i, raw_part in enumerate(raw_parts):
            prefix = f"parts[{i}]."
            if not isinstance(raw_part, dict):
                raise ctx.error(f"parts[{i}]", f"must be a mapping, got {raw_part!r}")
            _check_keys(_Context(where, f"object {name!r}: part {i}"), raw_part, _PART_KEYS)
            parts.append(_parse_part(ctx, prefix, raw_part, materials, folder))
    else:
        parts = [_parse_part(ctx, "", entry, materials, folder)]
    try:
        return ObjectSpec(name=name, tags=tags, parts=tuple(parts))
    except _FieldError as exc:  # the whole object's checks (extent, grasp width, mass)
        raise ctx.error(exc.field_name, exc.reason) from None


def _read_yaml(path: Path) -> object:
    where = str(path)
    if not path.is_file():
        raise CatalogError(f"{where}: catalog file not found")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CatalogError(f"{where}: cannot read catalog: {exc}") from None
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = exc.problem or str(exc)
        raise CatalogError(f"{where}: not valid YAML{at}: {problem}") from None
    except yaml.YAMLError as exc:
        raise CatalogError(f"{where}: not valid YAML: {exc}") from None


def load_catalog(path: str | os.PathLike[str] | None = None) -> Catalog:
    """Read and validate a catalog file (``None``: the shipped one).

    Raises :class:`CatalogError` naming the file, the entry and the field on any problem.
    """
    file_path = default_catalog_path() if path is None else Path(path).expanduser()
    where = str(file_path)
    data = _read_yaml(file_path)
    if not isinstance(data, dict):
        raise CatalogError(
            f"{where}: top level must be a mapping with 'materials' and 'objects',"
            f" got {type(data).__name__}"
        )
    for key in data:
        if key not in _TOP_KEYS:
            raise CatalogError(
                f"{where}: field {str(key)!r}: unknown top-level key;"
                f" expected {', '.join(_TOP_KEYS)}"
            )
    for key in _TOP_KEYS:
        if key not in data:
            raise CatalogError(f"{where}: field {key!r}: missing required top-level field")

    raw_materials = data["materials"]
    if not isinstance(raw_materials, dict) or not raw_materials:
        raise CatalogError(
            f"{where}: field 'materials': must be a non-empty mapping of name to fields"
        )
    materials = {
        str(name): _parse_material(where, name, entry) for name, entry in raw_materials.items()
    }

    raw_objects = data["objects"]
    if not isinstance(raw_objects, list) or not raw_objects:
        raise CatalogError(f"{where}: field 'objects': must be a non-empty list of objects")
    folder = file_path.resolve().parent
    objects: list[ObjectSpec] = []
    seen: dict[str, int] = {}
    for index, entry in enumerate(raw_objects):
        obj = _parse_object(where, index, entry, materials, folder)
        if obj.name in seen:
            raise CatalogError(
                f"{where}: object {obj.name!r}: field 'name': duplicate name"
                f" (objects #{seen[obj.name]} and #{index})"
            )
        seen[obj.name] = index
        objects.append(obj)
    return Catalog(
        path=file_path.resolve(),
        materials=types.MappingProxyType(materials),
        objects=tuple(objects),
    )
