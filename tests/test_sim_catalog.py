"""Tests for the object catalog (tdhl.sim.catalog) and the shipped objects.yaml."""

from __future__ import annotations

import math
import re
import textwrap
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from tdhl.sim.catalog import (
    MATERIAL_CLASSES,
    SHAPES,
    Catalog,
    CatalogError,
    Material,
    PartSpec,
    default_catalog_path,
    load_catalog,
    read_obj_vertices,
)

FRICTION_RANGES = {"metal": (0.1, 0.3), "plastic": (0.3, 0.5), "rubber": (0.5, 0.8)}


@pytest.fixture(scope="module")
def shipped() -> Catalog:
    return load_catalog()


# --------------------------------------------------------------------------- shipped catalog


def test_shipped_catalog_loads_from_default_path(shipped: Catalog) -> None:
    assert default_catalog_path().is_file()
    assert shipped.path == default_catalog_path()
    assert len(shipped.objects) == len(shipped.names()) >= 43


def test_train_set_is_ten_per_class_by_tag_and_by_material(shipped: Catalog) -> None:
    train = shipped.select("train")
    assert len(train) == 30
    by_tag = Counter(cls for obj in train for cls in FRICTION_RANGES if cls in obj.tags)
    assert by_tag == {"metal": 10, "plastic": 10, "rubber": 10}
    by_material = Counter(obj.material.material_class for obj in train)
    assert by_material == {"metal": 10, "plastic": 10, "rubber": 10}
    for obj in train:
        assert obj.material_classes() == (obj.material.material_class,)
        assert obj.material.material_class in obj.tags, obj.name


def test_train_friction_within_class_ranges(shipped: Catalog) -> None:
    for obj in shipped.select("train"):
        low, high = FRICTION_RANGES[obj.material.material_class]
        assert low <= obj.material.friction <= high, (obj.name, obj.material)
    # the classes must also be separable by friction alone (the paper's premise)
    frictions = {
        cls: [o.material.friction for o in shipped.select("train") if cls in o.tags]
        for cls in FRICTION_RANGES
    }
    assert max(frictions["metal"]) < min(frictions["plastic"]) or math.isclose(
        max(frictions["metal"]), min(frictions["plastic"])
    )
    assert max(frictions["plastic"]) < min(frictions["rubber"])


def test_train_uses_several_distinct_materials_and_shapes(shipped: Catalog) -> None:
    train = shipped.select("train")
    for cls in FRICTION_RANGES:
        names = {o.material.name for o in train if o.material.material_class == cls}
        assert len(names) >= 6, (cls, names)
    shapes = Counter(o.parts[0].shape for o in train)
    assert set(shapes) == {"box", "cylinder", "sphere", "capsule", "cone", "prism"}


def test_train_shape_sizes_fit_the_gripper(shipped: Catalog) -> None:
    for obj in shipped.select("train"):
        (part,) = obj.parts
        s = part.size
        assert part.shape in obj.tags, obj.name
        if part.shape == "box":
            assert all(0.025 <= v <= 0.06 for v in s), obj.name
        elif part.shape == "cylinder":
            assert 0.015 <= s[0] <= 0.03 and 0.03 <= s[1] <= 0.08, obj.name
        elif part.shape == "sphere":
            assert 0.015 <= s[0] <= 0.03, obj.name
        elif part.shape == "capsule":
            assert 0.012 <= s[0] <= 0.025 and 0.03 <= s[1] <= 0.06, obj.name
        elif part.shape == "prism":
            assert 0.03 <= s[0] <= 0.05 and 0.03 <= s[1] <= 0.06, obj.name
        elif part.shape == "cone":
            # a flat pad holds a cone only if mu > tan(half-angle): slender, never metal
            assert s[0] / s[1] <= 0.3, obj.name
            assert obj.material.material_class in ("plastic", "rubber"), obj.name
        else:
            pytest.fail(f"unexpected train shape {part.shape} for {obj.name}")


def test_other_sets(shipped: Catalog) -> None:
    unseen = {o.name for o in shipped.select("unseen")}
    assert unseen == {
        "ceramic_cup",
        "leather_ball",
        "metal_prism_block",
        "plastic_cone",
        "irregular_rubber_part",
    }
    cup = shipped.get("ceramic_cup")
    assert [p.shape for p in cup.parts] == ["cylinder", "box"]
    assert cup.material_classes() == ("ceramic",)
    assert shipped.get("leather_ball").parts[0].shape == "sphere"
    assert shipped.get("leather_ball").material.material_class == "leather"
    assert shipped.get("metal_prism_block").parts[0].shape == "prism"
    assert shipped.get("metal_prism_block").material.material_class == "metal"
    assert shipped.get("plastic_cone").parts[0].shape == "cone"
    assert shipped.get("plastic_cone").material.material_class == "plastic"
    assert shipped.get("irregular_rubber_part").parts[0].shape == "mesh"
    assert shipped.get("irregular_rubber_part").material.material_class == "rubber"

    stress = shipped.select("stress")
    assert len(stress) == 5
    for obj in stress:
        assert 2 <= len(obj.parts) <= 3, obj.name
        assert len(obj.material_classes()) >= 2, obj.name
    assert sum(any(p.shape == "mesh" for p in o.parts) for o in stress) >= 2
    assert "mug_like_part" in {o.name for o in stress}


def test_task_objects(shipped: Catalog) -> None:
    ball = shipped.get("glass_ball")
    assert "task:slippery_vibration" in ball.tags
    assert ball.parts[0].shape == "sphere" and ball.parts[0].size == (0.02,)
    assert ball.material.material_class == "glass"
    assert 0.1 <= ball.material.friction <= 0.2
    pegs = {o.name: o for o in shipped.select("task:peg_in_hole")}
    assert set(pegs) == {"square_peg", "round_peg"}
    assert pegs["square_peg"].parts[0].shape == "box"
    assert pegs["square_peg"].parts[0].size == (0.02, 0.02, 0.06)
    assert pegs["round_peg"].parts[0].shape == "cylinder"
    assert pegs["round_peg"].parts[0].size == (0.01, 0.06)
    for peg in pegs.values():
        assert peg.material.name in ("steel", "aluminium")


def test_every_object_is_light_and_graspable(shipped: Catalog) -> None:
    for obj in shipped.objects:
        mass = obj.mass_kg()
        assert 0.0 < mass <= 1.0, (obj.name, mass)
        low, high = obj.aabb()
        width_x, width_y = high[0] - low[0], high[1] - low[1]
        # the narrower horizontal extent is the one a top grasp closes on
        grasp = min(width_x, width_y)
        assert 0.02 - 1e-9 <= grasp <= 0.07 + 1e-9, (obj.name, grasp)


def test_dominant_part_is_listed_first(shipped: Catalog) -> None:
    for obj in shipped.objects:
        assert obj.material is obj.parts[0].material, obj.name


def test_every_shape_and_class_is_used_and_names_unique(shipped: Catalog) -> None:
    used_shapes = {p.shape for o in shipped.objects for p in o.parts}
    assert used_shapes == set(SHAPES)
    used_classes = {m.material_class for m in shipped.materials.values()}
    assert used_classes == set(MATERIAL_CLASSES)
    names = shipped.names()
    assert len(names) == len(set(names))


def test_shipped_material_properties_are_plausible(shipped: Catalog) -> None:
    effusivity = {
        "metal": (7000, 37500),
        "plastic": (450, 850),
        "rubber": (300, 650),
        "glass": (1200, 1600),
        "ceramic": (1500, 2000),
        "leather": (300, 500),
        "wood": (300, 700),
    }
    for material in shipped.materials.values():
        low, high = effusivity[material.material_class]
        assert low <= material.effusivity <= high, material.name
        assert material.temperature_c == 22.0
        assert 0.05 <= material.roughness_um <= 50.0, material.name
        assert 0.05 <= material.texture_period_mm <= 2.0, material.name
        assert 0.0 <= material.restitution <= 0.5, material.name
    signatures = {(m.roughness_um, m.texture_period_mm) for m in shipped.materials.values()}
    assert len(signatures) == len(shipped.materials)


def test_shipped_meshes_exist_and_are_closed_convex(shipped: Catalog) -> None:
    meshes = {p.mesh for o in shipped.objects for p in o.parts if p.mesh is not None}
    assert len(meshes) >= 2
    for path in meshes:
        assert path.is_absolute() and path.is_file(), path
        vertices = read_obj_vertices(path)
        assert 4 <= len(vertices) <= 64
        faces = [
            tuple(int(w.split("/")[0]) - 1 for w in line.split()[1:])
            for line in path.read_text().splitlines()
            if line.startswith("f ")
        ]
        edges = Counter(
            tuple(sorted((f[i], f[(i + 1) % len(f)]))) for f in faces for i in range(len(f))
        )
        assert set(edges.values()) == {2}, path  # closed, manifold
        hull = ConvexHull(vertices)
        assert len(hull.vertices) == len(vertices), path  # every vertex on the hull: convex
        # outward winding: each face normal points away from the centroid
        centre = vertices.mean(axis=0)
        for f in faces:
            a, b, c = vertices[list(f[:3])]
            assert np.dot(np.cross(b - a, c - a), a - centre) > 0.0, (path, f)
        assert np.linalg.norm(centre) < 0.005, path  # centred near the origin


# --------------------------------------------------------------------------- volumes

_STEEL = Material(
    name="steel",
    friction=0.2,
    density=8000.0,
    effusivity=14000.0,
    temperature_c=22.0,
    roughness_um=0.8,
    texture_period_mm=0.4,
    stiffness=2e5,
    max_force_n=400.0,
    material_class="metal",
)


def test_primitive_volumes() -> None:
    def part(shape: str, *size: float) -> PartSpec:
        return PartSpec(shape=shape, size=size, material=_STEEL, offset=(0.0, 0.0, 0.0))

    assert part("box", 0.04, 0.04, 0.04).volume_m3() == pytest.approx(6.4e-5)
    assert part("box", 0.01, 0.02, 0.03).volume_m3() == pytest.approx(6.0e-6)
    assert part("sphere", 0.02).volume_m3() == pytest.approx(4.0 / 3.0 * math.pi * 8e-6)
    assert part("cylinder", 0.01, 0.06).volume_m3() == pytest.approx(math.pi * 1e-4 * 0.06)
    # capsule: cylinder of length 0.04 plus one whole sphere of radius 0.01
    assert part("capsule", 0.01, 0.04).volume_m3() == pytest.approx(
        1.2566370614359173e-05 + 4.1887902047863905e-06
    )
    assert part("cone", 0.03, 0.09).volume_m3() == pytest.approx(math.pi * 9e-4 * 0.09 / 3.0)
    # prism side 0.04: triangle height 0.034641, area 0.5 * 0.04 * 0.034641 = 6.9282e-4 m^2
    assert part("prism", 0.04, 0.05).volume_m3() == pytest.approx(6.9282032e-4 * 0.05)
    assert part("box", 0.04, 0.04, 0.04).mass_kg() == pytest.approx(6.4e-5 * 8000.0)


def test_mesh_hull_volume_of_unit_cube(tmp_path: Path) -> None:
    cube = tmp_path / "cube.obj"
    corners = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    cube.write_text(
        "# unit cube\n"
        + "".join(f"v {x} {y} {z}\n" for x, y, z in corners)
        + "v 0 0 0\n"  # interior point: must not change the hull
        + "f 1 2 3\n"
    )
    part = PartSpec(shape="mesh", size=(0.02, 0.03, 0.05), material=_STEEL, mesh=cube)
    assert part.volume_m3() == pytest.approx(0.02 * 0.03 * 0.05)
    low, high = part.aabb()
    assert low == pytest.approx((-0.01, -0.015, -0.025))
    assert high == pytest.approx((0.01, 0.015, 0.025))


def test_cone_and_prism_bounds_put_the_centroid_at_the_offset() -> None:
    cone = PartSpec(shape="cone", size=(0.02, 0.08), material=_STEEL, offset=(0.0, 0.0, 0.1))
    low, high = cone.aabb()
    assert low == pytest.approx((-0.02, -0.02, 0.08))
    assert high == pytest.approx((0.02, 0.02, 0.16))
    prism = PartSpec(shape="prism", size=(0.06, 0.05), material=_STEEL)
    tri_h = math.sqrt(3.0) / 2.0 * 0.06
    low, high = prism.aabb()
    assert low == pytest.approx((-0.03, -0.025, -tri_h / 3))
    assert high == pytest.approx((0.03, 0.025, 2 * tri_h / 3))


def test_dataclasses_validate_direct_construction() -> None:
    with pytest.raises(CatalogError, match="material 'steel': field 'friction'"):
        Material(**{**_STEEL.__dict__, "friction": 2.5})
    with pytest.raises(CatalogError, match="class"):
        Material(**{**_STEEL.__dict__, "material_class": "unobtainium"})
    with pytest.raises(CatalogError, match="size"):
        PartSpec(shape="sphere", size=(0.01, 0.02), material=_STEEL)
    with pytest.raises(CatalogError, match="mesh"):
        PartSpec(shape="mesh", size=(1.0, 1.0, 1.0), material=_STEEL)


# --------------------------------------------------------------------------- malformed files

_MATERIALS = """\
materials:
  steel:
    friction: 0.2
    density: 7850
    effusivity: 14000
    temperature_c: 22.0
    roughness_um: 0.8
    texture_period_mm: 0.4
    stiffness: 2e5
    max_force_n: 400
    restitution: 0.1
    class: metal
  rubber:
    friction: 0.7
    density: 1100
    effusivity: 500
    temperature_c: 22.0
    roughness_um: 3.0
    texture_period_mm: 0.8
    stiffness: 1.0e4
    max_force_n: 400
    class: rubber
"""

_GOOD_OBJECTS = """\
objects:
  - name: steel_cube_40
    material: steel
    shape: box
    size: [0.04, 0.04, 0.04]
    tags: [mine, shiny]
  - name: squishy
    tags: [mine]
    parts:
      - {shape: cylinder, size: [0.02, 0.05], material: rubber, offset: [0, 0, 0]}
      - {shape: sphere, size: [0.02], material: steel, offset: [0, 0, 0.045]}
"""


def _write(tmp_path: Path, text: str, name: str = "objects.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def _where(path: Path) -> str:
    return re.escape(str(path))


def test_user_catalog_with_custom_tags(tmp_path: Path) -> None:
    catalog = load_catalog(_write(tmp_path, _MATERIALS + _GOOD_OBJECTS))
    assert [o.name for o in catalog.select("mine")] == ["steel_cube_40", "squishy"]
    assert [o.name for o in catalog.select("shiny")] == ["steel_cube_40"]
    assert catalog.tags() == ("mine", "shiny")
    assert catalog.materials["steel"].stiffness == 2e5  # "2e5" read as a number
    assert catalog.materials["rubber"].restitution == 0.0  # optional, default
    squishy = catalog.get("squishy")
    assert squishy.material_classes() == ("rubber", "metal")
    # the steel sphere (0.26 kg) outweighs the rubber cylinder (0.07 kg)
    assert squishy.material.name == "steel"
    assert squishy.mass_kg() == pytest.approx(
        1100 * math.pi * 0.02**2 * 0.05 + 7850 * 4 / 3 * math.pi * 0.02**3
    )


def test_select_and_get_unknown(tmp_path: Path, shipped: Catalog) -> None:
    assert len(shipped.select("train")) == 30
    with pytest.raises(CatalogError, match=r"unknown tag 'nope'.*train"):
        shipped.select("nope")
    with pytest.raises(CatalogError, match=r"unknown object 'steel_cube_4'.*steel_cube_40"):
        shipped.get("steel_cube_4")
    catalog = load_catalog(_write(tmp_path, _MATERIALS + _GOOD_OBJECTS))
    with pytest.raises(CatalogError, match=_where(catalog.path) + r".*unknown tag 'train'.*mine"):
        catalog.select("train")


def _object(body: str) -> str:
    return _MATERIALS + "objects:\n" + textwrap.indent(textwrap.dedent(body), "  ")


@pytest.mark.parametrize(
    ("body", "pattern"),
    [
        (
            "- {name: thing, tags: [a], shape: box, size: [0.04, 0.04, 0.04], material: gold}\n",
            r"object 'thing': field 'material': unknown material 'gold'",
        ),
        (
            "- {name: thing, tags: [a], shape: box, material: steel}\n",
            r"object 'thing': field 'size': missing",
        ),
        (
            "- {name: thing, shape: box, size: [0.04, 0.04, 0.04], material: steel}\n",
            r"object 'thing': field 'tags': missing",
        ),
        (
            "- {name: thing, tags: [], shape: box, size: [0.04, 0.04, 0.04], material: steel}\n",
            r"object 'thing': field 'tags': must be a non-empty list",
        ),
        (
            "- {name: thing, tags: [a], shape: box, size: [0.04, -0.01, 0.04], material: steel}\n",
            r"object 'thing': field 'size': must be positive, got \[0.04, -0.01, 0.04\]",
        ),
        (
            "- {name: thing, tags: [a], shape: box, size: [0.04, 0.04], material: steel}\n",
            r"object 'thing': field 'size': shape 'box' takes 3 entries",
        ),
        (
            "- {name: thing, tags: [a], shape: box, size: [0.04, big, 0.04], material: steel}\n",
            r"object 'thing': field 'size': must be a number, got 'big'",
        ),
        (
            "- {name: thing, tags: [a], shape: box, size: [0.04, .nan, 0.04], material: steel}\n",
            r"object 'thing': field 'size': must be a finite number",
        ),
        (
            "- {name: thing, tags: [a], shape: pyramid, size: [0.04], material: steel}\n",
            r"object 'thing': field 'shape': unknown shape 'pyramid'; known shapes: box, cylinder,"
            r" sphere, capsule, cone, prism, mesh",
        ),
        (
            "- {name: thing, tags: [a], shape: mesh, material: steel}\n",
            r"object 'thing': field 'mesh': missing",
        ),
        (
            "- {name: thing, tags: [a], shape: mesh, mesh: nowhere.obj, material: steel}\n",
            r"object 'thing': field 'mesh': mesh file not found: .*nowhere\.obj",
        ),
        (
            "- {name: thing, tags: [a], shape: box, size: [0.04, 0.04, 0.04], material: steel,"
            " colour: red}\n",
            r"object 'thing': field 'colour': unknown key",
        ),
        (
            "- {name: thing, tags: [a], shape: box, size: [0.04, 0.04, 0.04], material: steel,"
            " offest: [0, 0, 0]}\n",
            r"object 'thing': field 'offest': unknown key \(did you mean 'offset'\?\)",
        ),
        (
            "- name: thing\n  tags: [a]\n  shape: box\n  parts:\n"
            "    - {shape: box, size: [0.04, 0.04, 0.04], material: steel}\n",
            r"object 'thing': field 'parts': give either .* not both",
        ),
        (
            "- name: thing\n  tags: [a]\n  parts:\n"
            "    - {shape: box, size: [0.04, 0.04, 0.04], material: steel}\n"
            "    - {shape: sphere, size: [0.0], material: rubber}\n",
            r"object 'thing': field 'parts\[1\]\.size': must be positive",
        ),
        (
            "- name: thing\n  tags: [a]\n  parts:\n"
            "    - {shape: box, size: [0.04, 0.04, 0.04], material: steel, wobble: 1}\n",
            r"object 'thing': part 0: field 'wobble': unknown key",
        ),
        (
            "- {name: thing, tags: [a], shape: box, size: [0.04, 0.04, 0.04], material: steel}\n"
            "- {name: thing, tags: [b], shape: sphere, size: [0.02], material: steel}\n",
            r"object 'thing': field 'name': duplicate name",
        ),
        (
            "- {tags: [a], shape: sphere, size: [0.02], material: steel}\n",
            r"object #0: field 'name': missing",
        ),
        (
            "- {name: thing, tags: [a], shape: sphere, size: [0.02], material: steel,"
            " offset: [0, 0]}\n",
            r"object 'thing': field 'offset': must be 3 numbers",
        ),
    ],
)
def test_malformed_object_raises_naming_file_object_field(
    tmp_path: Path, body: str, pattern: str
) -> None:
    path = _write(tmp_path, _object(body))
    with pytest.raises(CatalogError, match=_where(path) + ": " + pattern):
        load_catalog(path)


@pytest.mark.parametrize(
    ("old", "new", "pattern"),
    [
        (
            "friction: 0.2",
            "friction: 2.5",
            r"material 'steel': field 'friction': must be in \[0, 2\]",
        ),
        ("friction: 0.2", "friction: -0.1", r"material 'steel': field 'friction': must be in"),
        ("    density: 7850\n", "", r"material 'steel': field 'density': missing"),
        ("    class: metal\n", "", r"material 'steel': field 'class': missing"),
        ("class: metal", "class: unobtainium", r"material 'steel': field 'class': unknown"),
        (
            "density: 7850",
            "density: 0",
            r"material 'steel': field 'density': must be in \[10, 22600\] kg/m\^3, got 0",
        ),
        ("density: 7850", "density: heavy", r"material 'steel': field 'density': must be a number"),
        ("density: 7850", "density: .inf", r"material 'steel': field 'density': must be a finite"),
        ("density: 7850", "densty: 7850", r"material 'steel': field 'densty': unknown key"),
        ("restitution: 0.1", "restitution: 1.5", r"material 'steel': field 'restitution'"),
    ],
)
def test_malformed_material_raises_naming_file_material_field(
    tmp_path: Path, old: str, new: str, pattern: str
) -> None:
    assert old in _MATERIALS
    text = _MATERIALS.replace(old, new, 1) + _GOOD_OBJECTS
    path = _write(tmp_path, text)
    with pytest.raises(CatalogError, match=_where(path) + ": " + pattern):
        load_catalog(path)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("- just\n- a list\n", r"top level must be a mapping"),
        ("materials: {}\nobjects: []\n", r"field 'materials': must be a non-empty mapping"),
        (_MATERIALS, r"field 'objects': missing"),
        (_GOOD_OBJECTS, r"field 'materials': missing"),
        (_MATERIALS + "objects: []\n", r"field 'objects': must be a non-empty list"),
        (_MATERIALS + _GOOD_OBJECTS + "extras: 1\n", r"field 'extras': unknown top-level key"),
        ("materials: [unclosed\n", r"not valid YAML"),
        (_MATERIALS + _GOOD_OBJECTS + "materials: {}\n", r"not valid YAML at line 34.*duplicate"),
    ],
)
def test_malformed_file_raises_naming_file(tmp_path: Path, text: str, pattern: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(CatalogError, match=_where(path) + ": " + pattern):
        load_catalog(path)


def test_missing_file_raises(tmp_path: Path) -> None:
    path = tmp_path / "absent.yaml"
    with pytest.raises(CatalogError, match=_where(path) + ": catalog file not found"):
        load_catalog(path)


def test_mesh_paths_resolve_against_the_yaml_folder(tmp_path: Path) -> None:
    (tmp_path / "shapes").mkdir()
    tet = tmp_path / "shapes" / "tet.obj"
    tet.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    body = (
        "- {name: tet, tags: [a], shape: mesh, mesh: shapes/tet.obj, scale: 0.06,"
        " material: rubber}\n"
        "- {name: tet2, tags: [a], shape: mesh, mesh: shapes/tet.obj, size: [0.06, 0.03, 0.03],"
        " material: rubber}\n"
    )
    catalog = load_catalog(_write(tmp_path, _object(body)))
    tet_part = catalog.get("tet").parts[0]
    assert tet_part.mesh == tet.resolve()
    assert tet_part.size == (0.06, 0.06, 0.06)
    assert tet_part.volume_m3() == pytest.approx(0.06**3 / 6.0)
    assert catalog.get("tet2").parts[0].volume_m3() == pytest.approx(0.06 * 0.03 * 0.03 / 6.0)


def test_degenerate_mesh_is_rejected(tmp_path: Path) -> None:
    flat = tmp_path / "flat.obj"
    flat.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n")
    body = "- {name: flat, tags: [a], shape: mesh, mesh: flat.obj, material: rubber}\n"
    path = _write(tmp_path, _object(body))
    with pytest.raises(CatalogError, match=_where(path) + r": object 'flat': field 'mesh'.*flat"):
        load_catalog(path)


# --------------------------------------------------------------------------- unseen materials


def test_unseen_materials_catalog_is_new_materials_in_training_shapes(shipped: Catalog) -> None:
    from dataclasses import astuple

    from tdhl.sim.catalog import UNSEEN_MATERIALS_TAG, unseen_materials_catalog_path

    unseen = load_catalog(unseen_materials_catalog_path())
    objects = unseen.select(UNSEEN_MATERIALS_TAG)
    assert len(objects) == len(unseen.objects) >= 16
    # none of its materials is in the shipped catalog: not by name, not by value
    assert not set(unseen.materials) & set(shipped.materials)
    shipped_values = {astuple(m)[1:] for m in shipped.materials.values()}
    assert not {astuple(m)[1:] for m in unseen.materials.values()} & shipped_values
    classes = Counter(o.material.material_class for o in objects)
    assert set(classes) == {"metal", "plastic", "rubber", "wood"} and min(classes.values()) >= 3
    train_shapes = {p.shape for o in shipped.select("train") for p in o.parts}
    for obj in objects:
        assert len(obj.parts) == 1 and obj.parts[0].shape in train_shapes, obj.name
        assert obj.material.material_class in obj.tags, obj.name
        assert 0.0 < obj.mass_kg() <= 1.0, obj.name
        low, high = obj.aabb()
        assert 0.02 - 1e-9 <= min(high[0] - low[0], high[1] - low[1]) <= 0.07 + 1e-9, obj.name
    # it reaches past the training materials where touch decides (module docstring of the file)
    train = shipped.select("train")
    lowest_train_metal = min(o.material.effusivity for o in train if "metal" in o.tags)
    assert min(o.material.effusivity for o in objects if "metal" in o.tags) < lowest_train_metal
    lowest_train_plastic = min(o.material.friction for o in train if "plastic" in o.tags)
    assert min(o.material.friction for o in objects if "plastic" in o.tags) < lowest_train_plastic
