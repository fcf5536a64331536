# tdhl generalisation catalog: unseen MATERIALS (docs/design.md §4.2, §6.2). Read by
# tdhl.sim.catalog.load_catalog(tdhl.sim.catalog.unseen_materials_catalog_path()); the scenario
# `unseen_materials` of `tdhl reproduce` draws GraspPlace objects from it (tag unseen_materials).
#
# Every material here is absent from the shipped catalog (objects.yaml), by name and by value
# (tests/test_sim_catalog.py checks both): four metals, five plastics, four rubbers, three woods.
# The shapes are the training set's kinds and sizes, so the scenario asks one thing: can an agent
# that learned what a metal, a plastic, a rubber or a wood feels like handle ones it never touched?
# Some are chosen to sit at the edges of what the training materials span: Inconel's effusivity
# (6,611) is below every training metal's (titanium 7,172: a metal that cools the pads least);
# PTFE's friction (0.12) is far below every training plastic's (0.30-0.48); EVA foam and balsa are
# lighter and softer than any training object of their class.
#
# Units and sources: as objects.yaml. effusivity e = sqrt(k * rho * c) from the k [W/(m K)],
# rho [kg/m^3], c [J/(kg K)] given beside each material:
#   metals  Incropera & DeWitt, Fundamentals of Heat and Mass Transfer, Table A.1 (300 K);
#   woods   Incropera & DeWitt Table A.3 (pine, hardwoods across the grain); balsa from
#           Engineering ToolBox "Wood species - thermal conductivity" and typical c of dry wood;
#   polymers, rubbers: typical handbook / datasheet values (Engineering ToolBox thermal
#           conductivity and specific heat tables; MatWeb typical datasheets).
# friction: pad-on-material Coulomb mu, chosen within the paper's class ranges (metals 0.1-0.3,
# plastics 0.3-0.5, rubbers 0.5-0.8) except PTFE, whose low friction against elastomers is its
# defining property (published PTFE pairs 0.05-0.2). roughness_um / texture_period_mm: Ra and lay
# of the named finish (standard surface-finish charts, SPI mould finishes, wood grain spacing).
# stiffness: contact stiffness seen by the pad, scaled by each material's Young's modulus, in the
# class bands of objects.yaml. max_force_n: task definition (damage force of a solid part), not data.

materials:
  # ----------------------------------------------------------------------------- metals
  magnesium:        # pure magnesium, machined. k 156, rho 1740, c 1024 -> e 16672 (Incropera A.1)
    class: metal
    friction: 0.22
    density: 1740
    effusivity: 16672
    temperature_c: 22.0
    roughness_um: 1.2       # turned/milled, Ra 0.8-1.6
    texture_period_mm: 0.2  # feed per rev
    stiffness: 2.5e6        # E 45 GPa, the softest metal here
    max_force_n: 400
    restitution: 0.3
  nickel:           # pure nickel, polished. k 90.7, rho 8900, c 444 -> e 18932 (Incropera A.1)
    class: metal
    friction: 0.2
    density: 8900
    effusivity: 18932
    temperature_c: 22.0
    roughness_um: 0.2       # polished, Ra 0.1-0.4
    texture_period_mm: 0.05
    stiffness: 5.0e6        # E 200 GPa
    max_force_n: 800
    restitution: 0.35
  inconel:          # Inconel X-750, ground. k 11.7, rho 8510, c 439 -> e 6611 (Incropera A.1)
    class: metal
    friction: 0.16
    density: 8510
    effusivity: 6611
    temperature_c: 22.0
    roughness_um: 0.6       # ground, Ra 0.4-0.8
    texture_period_mm: 0.1  # grinding scratch spacing
    stiffness: 5.0e6        # E 214 GPa
    max_force_n: 900
    restitution: 0.3
  tin:              # pure tin, cast. k 66.6, rho 7310, c 227 -> e 10513 (Incropera A.1)
    class: metal
    friction: 0.27
    density: 7310
    effusivity: 10513
    temperature_c: 22.0
    roughness_um: 3.2       # sand/die cast skin, Ra 1.6-6.3
    texture_period_mm: 0.5
    stiffness: 2.0e6        # E 50 GPa
    max_force_n: 300        # soft metal: dents early
    restitution: 0.2
  # ----------------------------------------------------------------------------- plastics
  hdpe:             # high-density polyethylene, moulded. k 0.48, rho 955, c 1900 -> e 933 (handbook)
    class: plastic
    friction: 0.3
    density: 955
    effusivity: 933
    temperature_c: 22.0
    roughness_um: 0.8       # moulded, slightly waxy
    texture_period_mm: 0.3
    stiffness: 2.5e5        # E ~1 GPa
    max_force_n: 200
    restitution: 0.4
  ptfe:             # PTFE (Teflon), machined. k 0.25, rho 2200, c 1050 -> e 760 (handbook)
    class: plastic
    friction: 0.12          # PTFE against elastomers 0.05-0.2: the slipperiest plastic
    density: 2200
    effusivity: 760
    temperature_c: 22.0
    roughness_um: 1.6       # machined, Ra 0.8-3.2
    texture_period_mm: 0.2
    stiffness: 1.5e5        # E ~0.5 GPa
    max_force_n: 200
    restitution: 0.3
  pvc:              # rigid PVC, extruded. k 0.19, rho 1380, c 1000 -> e 512 (handbook)
    class: plastic
    friction: 0.45
    density: 1380
    effusivity: 512
    temperature_c: 22.0
    roughness_um: 0.4       # extruded, Ra ~0.4
    texture_period_mm: 0.5  # die lines
    stiffness: 6.0e5        # E ~3 GPa
    max_force_n: 250
    restitution: 0.35
  peek:             # PEEK, machined. k 0.25, rho 1320, c 1340 -> e 665 (datasheet)
    class: plastic
    friction: 0.38
    density: 1320
    effusivity: 665
    temperature_c: 22.0
    roughness_um: 0.8       # machined
    texture_period_mm: 0.15
    stiffness: 8.0e5        # E ~3.6 GPa, the stiffest plastic here
    max_force_n: 400
    restitution: 0.4
  polystyrene:      # general-purpose PS, moulded. k 0.13, rho 1050, c 1300 -> e 421 (handbook)
    class: plastic
    friction: 0.42
    density: 1050
    effusivity: 421
    temperature_c: 22.0
    roughness_um: 0.1       # glossy moulding
    texture_period_mm: 0.05
    stiffness: 6.0e5        # E ~3 GPa, brittle
    max_force_n: 120
    restitution: 0.4
  # ----------------------------------------------------------------------------- rubbers
  sbr:              # styrene-butadiene rubber, moulded. k 0.20, rho 940, c 1880 -> e 595 (handbook)
    class: rubber
    friction: 0.7
    density: 940
    effusivity: 595
    temperature_c: 22.0
    roughness_um: 3.0
    texture_period_mm: 0.7
    stiffness: 8.0e3
    max_force_n: 400
    restitution: 0.45
  fkm:              # fluoroelastomer (Viton), moulded. k 0.20, rho 1800, c 1660 -> e 773 (datasheet)
    class: rubber
    friction: 0.55
    density: 1800
    effusivity: 773
    temperature_c: 22.0
    roughness_um: 1.5
    texture_period_mm: 0.4
    stiffness: 2.5e4        # shore 75A
    max_force_n: 450
    restitution: 0.2
  tpu:              # thermoplastic polyurethane (shore 90A), FDM printed. k 0.25, rho 1200, c 1800 -> e 735
    class: rubber
    friction: 0.6
    density: 1200
    effusivity: 735
    temperature_c: 22.0
    roughness_um: 12.0      # FDM layers
    texture_period_mm: 0.2  # layer height
    stiffness: 4.0e4
    max_force_n: 500
    restitution: 0.35
  eva_foam:         # closed-cell EVA foam. k 0.04, rho 150, c 2000 -> e 110 (handbook, foams)
    class: rubber
    friction: 0.65
    density: 150
    effusivity: 110
    temperature_c: 22.0
    roughness_um: 20.0      # open cut cells
    texture_period_mm: 0.8  # cell size
    stiffness: 1.5e3        # the softest material of either catalog's rubbers but one
    max_force_n: 250
    restitution: 0.3
  # ----------------------------------------------------------------------------- woods
  pine:             # pine, planed. k 0.15, rho 640, c 2805 -> e 519 (Incropera A.3, yellow pine)
    class: wood
    friction: 0.42
    density: 640
    effusivity: 519
    temperature_c: 22.0
    roughness_um: 6.0       # planed
    texture_period_mm: 2.5  # ring spacing
    stiffness: 6.0e5
    max_force_n: 300
    restitution: 0.3
  maple:            # hard maple, sanded. k 0.16, rho 720, c 1255 -> e 380 (Incropera A.3, hardwoods)
    class: wood
    friction: 0.4
    density: 720
    effusivity: 380
    temperature_c: 22.0
    roughness_um: 4.0       # fine sanded
    texture_period_mm: 1.2
    stiffness: 9.0e5
    max_force_n: 400
    restitution: 0.35
  balsa:            # balsa, sawn. k 0.055, rho 140, c 2900 -> e 149 (Engineering ToolBox)
    class: wood
    friction: 0.48
    density: 140
    effusivity: 149
    temperature_c: 22.0
    roughness_um: 15.0      # sawn, open grain
    texture_period_mm: 1.0
    stiffness: 1.0e5        # very soft across the grain
    max_force_n: 150
    restitution: 0.2

objects:
  # =============================================================================== metals
  - {name: magnesium_cylinder_25x60,  tags: [unseen_materials, metal, cylinder], shape: cylinder, size: [0.025, 0.06],       material: magnesium}
  - {name: nickel_sphere_20,          tags: [unseen_materials, metal, sphere],   shape: sphere,   size: [0.02],              material: nickel}
  - {name: inconel_capsule_12x45,     tags: [unseen_materials, metal, capsule],  shape: capsule,  size: [0.012, 0.045],      material: inconel}
  - {name: tin_box_40x30x30,          tags: [unseen_materials, metal, box],      shape: box,      size: [0.04, 0.03, 0.03],  material: tin}
  # =============================================================================== plastics
  - {name: hdpe_cone_22x75,           tags: [unseen_materials, plastic, cone],     shape: cone,     size: [0.022, 0.075],      material: hdpe}
  - {name: ptfe_cylinder_20x50,       tags: [unseen_materials, plastic, cylinder], shape: cylinder, size: [0.02, 0.05],        material: ptfe}
  - {name: pvc_box_50x35x30,          tags: [unseen_materials, plastic, box],      shape: box,      size: [0.05, 0.035, 0.03], material: pvc}
  - {name: peek_prism_40x50,          tags: [unseen_materials, plastic, prism],    shape: prism,    size: [0.04, 0.05],        material: peek}
  - {name: ps_sphere_28,              tags: [unseen_materials, plastic, sphere],   shape: sphere,   size: [0.028],             material: polystyrene}
  # =============================================================================== rubbers
  - {name: sbr_sphere_28,             tags: [unseen_materials, rubber, sphere],   shape: sphere,   size: [0.028],             material: sbr}
  - {name: fkm_cylinder_20x45,        tags: [unseen_materials, rubber, cylinder], shape: cylinder, size: [0.02, 0.045],       material: fkm}
  - {name: tpu_capsule_18x45,         tags: [unseen_materials, rubber, capsule],  shape: capsule,  size: [0.018, 0.045],      material: tpu}
  - {name: eva_box_50x40x30,          tags: [unseen_materials, rubber, box],      shape: box,      size: [0.05, 0.04, 0.03],  material: eva_foam}
  # =============================================================================== woods
  - {name: pine_box_45x45x30,         tags: [unseen_materials, wood, box],      shape: box,      size: [0.045, 0.045, 0.03], material: pine}
  - {name: maple_cylinder_22x60,      tags: [unseen_materials, wood, cylinder], shape: cylinder, size: [0.022, 0.06],        material: maple}
  - {name: balsa_prism_45x55,         tags: [unseen_materials, wood, prism],    shape: prism,    size: [0.045, 0.055],       material: balsa}
