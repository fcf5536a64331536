# tdhl shipped object catalog (docs/design.md §4.2). Read by tdhl.sim.catalog.load_catalog.
#
# Units: metres, kg/m^3, N, N/m, W s^0.5 m^-2 K^-1, micrometres (roughness_um), mm (texture_period_mm).
# Object names carry the size fields in mm (radius for round shapes), e.g. alu_cylinder_25x60 is
# radius 25 mm, height 60 mm. Every grasped dimension is 20-70 mm (gripper opens 85 mm) and every
# object weighs at most 1.0 kg (mass = density * volume; tests/test_sim_catalog.py checks both).
#
# Sources of material data
#   friction   lateral Coulomb mu against the gripper's rubber-like pad. Dry rubber-on-X pair data
#              scatter widely (roughly 0.3 to >1), so every value is chosen within the paper's
#              published range for the class/pad pair: metals 0.1-0.3, plastics 0.3-0.5,
#              rubbers 0.5-0.8; other classes as noted.
#   density    [T] = Engineering ToolBox, "Densities of solids" / "Metals and alloys - densities";
#              metals: Incropera & DeWitt, Fundamentals of Heat and Mass Transfer, Table A.1 (300 K).
#   effusivity e = sqrt(k * rho * c), computed from the k [W/(m K)], rho, c [J/(kg K)] given
#              beside each material: metals from Incropera Table A.1 (300 K); glass, oak from
#              Incropera Table A.3; polymers, rubbers, porcelain, leather from typical handbook
#              values (Engineering ToolBox thermal conductivity / specific heat tables, MatWeb
#              typical datasheets).
#   roughness  Ra typical of the named finishing process, from standard surface-finish charts
#              (e.g. Engineering ToolBox "Surface roughness produced by common production methods";
#              SPI mould finishes for plastics); texture_period_mm is the matching lay spacing
#              (turning feed per rev, grinding grit scratch spacing, FDM layer height, grain).
#   stiffness  N/m contact stiffness seen by the pad (metals/glass 1e6-1e7, plastics 1e5-1e6,
#              rubbers 1e3-5e4), engineering choice scaled by each material's Young's modulus.
#   max_force_n grip force above which the object counts as damaged (task definition, not data).
#   temperature_c 22 for all (room temperature).

materials:
  # ----------------------------------------------------------------------------- metals
  steel:            # AISI 1010 plain carbon steel, turned. k 63.9, rho 7832, c 434 -> e 14738 (Incropera A.1)
    class: metal
    friction: 0.25          # within the paper's metal range 0.1-0.3
    density: 7832
    effusivity: 14738
    temperature_c: 22.0
    roughness_um: 1.6       # turned, Ra 1.6 (finish chart: turning 0.4-6.3)
    texture_period_mm: 0.25 # turning feed 0.25 mm/rev
    stiffness: 5.0e6
    max_force_n: 800
    restitution: 0.3
  stainless:        # AISI 304 stainless steel, ground. k 14.9, rho 7900, c 477 -> e 7493 (Incropera A.1)
    class: metal
    friction: 0.18          # within the paper's metal range 0.1-0.3
    density: 7900
    effusivity: 7493
    temperature_c: 22.0
    roughness_um: 0.4       # ground, Ra 0.4 (finish chart: grinding 0.1-1.6)
    texture_period_mm: 0.08 # grinding scratch spacing
    stiffness: 5.0e6
    max_force_n: 800
    restitution: 0.3
  aluminium:        # Al 2024-T6, milled. k 177, rho 2770, c 875 -> e 20712 (Incropera A.1)
    class: metal
    friction: 0.28          # within the paper's metal range 0.1-0.3
    density: 2770
    effusivity: 20712
    temperature_c: 22.0
    roughness_um: 0.8       # milled, Ra 0.8 (finish chart: milling 0.8-6.3)
    texture_period_mm: 0.15 # milling feed per tooth
    stiffness: 3.0e6
    max_force_n: 500
    restitution: 0.25
  brass:            # cartridge brass 70Cu-30Zn, fine turned. k 110, rho 8530, c 380 -> e 18883 (Incropera A.1)
    class: metal
    friction: 0.20          # within the paper's metal range 0.1-0.3
    density: 8530
    effusivity: 18883
    temperature_c: 22.0
    roughness_um: 0.8       # fine turned, Ra 0.8
    texture_period_mm: 0.12 # fine turning feed 0.12 mm/rev
    stiffness: 4.0e6
    max_force_n: 600
    restitution: 0.3
  copper:           # pure copper, cold drawn. k 401, rho 8933, c 385 -> e 37137 (Incropera A.1)
    class: metal
    friction: 0.22          # within the paper's metal range 0.1-0.3
    density: 8933
    effusivity: 37137
    temperature_c: 22.0
    roughness_um: 0.4       # drawn bar, Ra 0.4 (finish chart: drawing 0.2-3.2)
    texture_period_mm: 0.5  # drawing die lines
    stiffness: 4.0e6
    max_force_n: 500
    restitution: 0.2
  titanium:         # commercially pure titanium, bead blasted. k 21.9, rho 4500, c 522 -> e 7172 (Incropera A.1)
    class: metal
    friction: 0.15          # within the paper's metal range 0.1-0.3
    density: 4500
    effusivity: 7172
    temperature_c: 22.0
    roughness_um: 3.2       # bead blasted, Ra 3.2
    texture_period_mm: 0.1  # bead-crater spacing
    stiffness: 3.5e6
    max_force_n: 900
    restitution: 0.3
  zinc:             # zinc (die-cast zamak-like finish). k 116, rho 7140, c 389 -> e 17950 (Incropera A.1, pure Zn)
    class: metal
    friction: 0.24          # within the paper's metal range 0.1-0.3
    density: 7140
    effusivity: 17950
    temperature_c: 22.0
    roughness_um: 1.6       # die cast, Ra 1.6 (finish chart: die casting 0.8-1.6)
    texture_period_mm: 0.6  # die texture
    stiffness: 3.0e6
    max_force_n: 500
    restitution: 0.2
  bronze:           # commercial bronze 90Cu-10Al, cast and machined. k 52, rho 8800, c 420 -> e 13863 (Incropera A.1)
    class: metal
    friction: 0.12          # within the paper's metal range 0.1-0.3
    density: 8800
    effusivity: 13863
    temperature_c: 22.0
    roughness_um: 3.2       # rough machined casting, Ra 3.2
    texture_period_mm: 0.4  # coarse turning feed
    stiffness: 4.0e6
    max_force_n: 700
    restitution: 0.25
  # ----------------------------------------------------------------------------- plastics
  abs:              # ABS, injection moulded. k 0.17, rho 1050, c 1400 -> e 500 (typical handbook values)
    class: plastic
    friction: 0.40          # within the paper's plastic range 0.3-0.5
    density: 1050
    effusivity: 500
    temperature_c: 22.0
    roughness_um: 0.6       # moulded, SPI C-1 class finish ~Ra 0.6
    texture_period_mm: 0.3  # stone-finish mould texture
    stiffness: 4.0e5
    max_force_n: 220
    restitution: 0.4
  pla:              # PLA, FDM 3-D printed. k 0.13, rho 1240, c 1800 -> e 539 (typical handbook values)
    class: plastic
    friction: 0.45          # within the paper's plastic range 0.3-0.5
    density: 1240
    effusivity: 539
    temperature_c: 22.0
    roughness_um: 12.0      # FDM side walls, Ra ~10-15
    texture_period_mm: 0.2  # 0.2 mm layer height
    stiffness: 5.0e5
    max_force_n: 150
    restitution: 0.35
  pp:               # polypropylene, textured moulding. k 0.22, rho 905, c 1920 -> e 618 (typical handbook values)
    class: plastic
    friction: 0.33          # within the paper's plastic range 0.3-0.5
    density: 905
    effusivity: 618
    temperature_c: 22.0
    roughness_um: 3.0       # textured (SPI D-2 class) moulding, Ra ~3
    texture_period_mm: 1.0  # coarse mould texture
    stiffness: 2.0e5
    max_force_n: 180
    restitution: 0.4
  ldpe:             # low-density polyethylene. k 0.33, rho 920, c 1900 -> e 759 (typical handbook values)
    class: plastic
    friction: 0.30          # within the paper's plastic range 0.3-0.5 (waxy PE, low end)
    density: 920
    effusivity: 759
    temperature_c: 22.0
    roughness_um: 1.0       # moulded, Ra ~1
    texture_period_mm: 0.8  # flow lines
    stiffness: 1.0e5
    max_force_n: 150
    restitution: 0.3
  nylon:            # polyamide PA12, SLS printed. k 0.25, rho 1140, c 1670 -> e 690 (typical handbook values, PA6/PA12)
    class: plastic
    friction: 0.38          # within the paper's plastic range 0.3-0.5
    density: 1140
    effusivity: 690
    temperature_c: 22.0
    roughness_um: 10.0      # SLS surface, Ra ~10
    texture_period_mm: 0.12 # powder-grain / layer spacing
    stiffness: 3.0e5
    max_force_n: 300
    restitution: 0.4
  pmma:             # acrylic (PMMA), extruded/polished. k 0.19, rho 1180, c 1470 -> e 574 (typical handbook values)
    class: plastic
    friction: 0.48          # within the paper's plastic range 0.3-0.5 (smooth, large real contact area)
    density: 1180
    effusivity: 574
    temperature_c: 22.0
    roughness_um: 0.08      # polished sheet, Ra < 0.1
    texture_period_mm: 0.05 # polishing marks
    stiffness: 6.0e5
    max_force_n: 160
    restitution: 0.45
  pom:              # acetal (POM, Delrin), machined. k 0.31, rho 1410, c 1470 -> e 802 (typical handbook values)
    class: plastic
    friction: 0.31          # within the paper's plastic range 0.3-0.5 (self-lubricating, low end)
    density: 1410
    effusivity: 802
    temperature_c: 22.0
    roughness_um: 0.8       # turned, Ra 0.8
    texture_period_mm: 0.2  # turning feed
    stiffness: 5.0e5
    max_force_n: 280
    restitution: 0.45
  pc:               # polycarbonate, glossy moulding. k 0.20, rho 1200, c 1200 -> e 537 (typical handbook values)
    class: plastic
    friction: 0.42          # within the paper's plastic range 0.3-0.5
    density: 1200
    effusivity: 537
    temperature_c: 22.0
    roughness_um: 0.2       # glossy moulded (SPI A/B class), Ra ~0.2
    texture_period_mm: 0.1
    stiffness: 4.0e5
    max_force_n: 300
    restitution: 0.4
  pet:              # PET, blow moulded (unseen set only). k 0.20, rho 1380, c 1200 -> e 575 (typical handbook values)
    class: plastic
    friction: 0.36          # within the paper's plastic range 0.3-0.5
    density: 1380
    effusivity: 575
    temperature_c: 22.0
    roughness_um: 0.3       # blow moulded, Ra ~0.3
    texture_period_mm: 0.4
    stiffness: 4.0e5
    max_force_n: 200
    restitution: 0.35
  # ----------------------------------------------------------------------------- rubbers
  natural_rubber:   # natural rubber (NR), moulded. k 0.13, rho 920, c 1900 -> e 477 (typical handbook values)
    class: rubber
    friction: 0.75          # within the paper's rubber range 0.5-0.8
    density: 920
    effusivity: 477
    temperature_c: 22.0
    roughness_um: 2.5       # moulded, Ra ~2.5
    texture_period_mm: 0.6
    stiffness: 5.0e3
    max_force_n: 400
    restitution: 0.5
  neoprene:         # polychloroprene (CR). k 0.15, rho 1240, c 1700 -> e 562 (typical handbook values)
    class: rubber
    friction: 0.62          # within the paper's rubber range 0.5-0.8
    density: 1240
    effusivity: 562
    temperature_c: 22.0
    roughness_um: 4.0       # moulded, matte, Ra ~4
    texture_period_mm: 0.8
    stiffness: 1.0e4
    max_force_n: 400
    restitution: 0.3
  silicone:         # silicone rubber (VMQ), smooth moulded. k 0.20, rho 1100, c 1300 -> e 535 (typical handbook values)
    class: rubber
    friction: 0.70          # within the paper's rubber range 0.5-0.8
    density: 1100
    effusivity: 535
    temperature_c: 22.0
    roughness_um: 1.0       # smooth moulded, Ra ~1
    texture_period_mm: 0.3
    stiffness: 3.0e3
    max_force_n: 300
    restitution: 0.4
  epdm:             # EPDM, extruded. k 0.20, rho 860, c 2000 -> e 587 (typical handbook values)
    class: rubber
    friction: 0.55          # within the paper's rubber range 0.5-0.8
    density: 860
    effusivity: 587
    temperature_c: 22.0
    roughness_um: 6.0       # extruded profile, Ra ~6
    texture_period_mm: 1.2  # die lines
    stiffness: 8.0e3
    max_force_n: 350
    restitution: 0.35
  nbr:              # nitrile rubber (NBR). k 0.24, rho 1000, c 1400 -> e 580 (typical handbook values)
    class: rubber
    friction: 0.60          # within the paper's rubber range 0.5-0.8
    density: 1000
    effusivity: 580
    temperature_c: 22.0
    roughness_um: 3.2       # moulded, Ra ~3.2
    texture_period_mm: 0.5
    stiffness: 1.5e4
    max_force_n: 450
    restitution: 0.3
  polyurethane:     # cast polyurethane elastomer (shore 80A). k 0.17, rho 1200, c 1600 -> e 571 (typical handbook values)
    class: rubber
    friction: 0.52          # within the paper's rubber range 0.5-0.8 (hard elastomer, low end)
    density: 1200
    effusivity: 571
    temperature_c: 22.0
    roughness_um: 1.6       # cast, Ra ~1.6
    texture_period_mm: 0.4
    stiffness: 3.0e4
    max_force_n: 600
    restitution: 0.45
  butyl:            # butyl rubber (IIR), low rebound. k 0.09, rho 920, c 1950 -> e 402 (typical handbook values)
    class: rubber
    friction: 0.66          # within the paper's rubber range 0.5-0.8
    density: 920
    effusivity: 402
    temperature_c: 22.0
    roughness_um: 5.0       # moulded, Ra ~5
    texture_period_mm: 1.0
    stiffness: 6.0e3
    max_force_n: 350
    restitution: 0.1
  # ----------------------------------------------------------------------------- other classes
  glass:            # soda-lime glass, polished, slightly wet. k 1.05, rho 2500, c 750 -> e 1403 (handbook; cf. Incropera A.3)
    class: glass
    friction: 0.15          # 0.1-0.2 as the slippery task needs: lubricated rubber-on-glass (dry is far higher, ~0.9+)
    density: 2500
    effusivity: 1403
    temperature_c: 22.0
    roughness_um: 0.05      # polished/float glass, Ra <= 0.05
    texture_period_mm: 0.05
    stiffness: 2.0e6
    max_force_n: 60         # fragile
    restitution: 0.4
  porcelain:        # glazed porcelain/stoneware. k 1.5, rho 2400, c 1085 -> e 1976 (typical handbook values)
    class: ceramic
    friction: 0.35          # glazed ceramic against the pad, chosen between the glass and plastic ranges
    density: 2400
    effusivity: 1976
    temperature_c: 22.0
    roughness_um: 0.3       # glaze, Ra ~0.3
    texture_period_mm: 0.5  # glaze ripple
    stiffness: 2.0e6
    max_force_n: 120
    restitution: 0.3
  leather:          # vegetable-tanned leather. k 0.14, rho 860, c 1500 -> e 425 (typical handbook values; Engineering ToolBox rho 860)
    class: leather
    friction: 0.60          # leather against the rubber pad, rubber-like range 0.5-0.8
    density: 860
    effusivity: 425
    temperature_c: 22.0
    roughness_um: 30.0      # grain side, Ra ~20-40
    texture_period_mm: 1.5  # grain pattern spacing
    stiffness: 2.0e4
    max_force_n: 300
    restitution: 0.1
  oak:              # oak, sanded, across the grain. k 0.17, rho 545, c 2385 -> e 470 (Incropera A.3, oak cross grain)
    class: wood
    friction: 0.45          # dry wood against the pad, plastic-like range 0.3-0.5
    density: 545
    effusivity: 470
    temperature_c: 22.0
    roughness_um: 8.0       # sanded, Ra ~5-10
    texture_period_mm: 1.8  # grain (ring) spacing
    stiffness: 8.0e5
    max_force_n: 350
    restitution: 0.3

objects:
  # =============================================================================== train: metals
  - {name: steel_cube_40,           tags: [train, metal, box],      shape: box,      size: [0.04, 0.04, 0.04],   material: steel}
  - {name: alu_cylinder_25x60,      tags: [train, metal, cylinder], shape: cylinder, size: [0.025, 0.06],        material: aluminium}
  - {name: brass_sphere_20,         tags: [train, metal, sphere],   shape: sphere,   size: [0.02],               material: brass}
  - {name: stainless_capsule_15x40, tags: [train, metal, capsule],  shape: capsule,  size: [0.015, 0.04],        material: stainless}
  - {name: copper_cylinder_15x50,   tags: [train, metal, cylinder], shape: cylinder, size: [0.015, 0.05],        material: copper}
  - {name: titanium_prism_40x50,    tags: [train, metal, prism],    shape: prism,    size: [0.04, 0.05],         material: titanium}
  - {name: zinc_box_30x50x25,       tags: [train, metal, box],      shape: box,      size: [0.03, 0.05, 0.025],  material: zinc}
  - {name: steel_sphere_25,         tags: [train, metal, sphere],   shape: sphere,   size: [0.025],              material: steel}
  - {name: alu_box_60x40x30,        tags: [train, metal, box],      shape: box,      size: [0.06, 0.04, 0.03],   material: aluminium}
  - {name: bronze_capsule_12x50,    tags: [train, metal, capsule],  shape: capsule,  size: [0.012, 0.05],        material: bronze}
  # =============================================================================== train: plastics
  - {name: abs_sphere_25,           tags: [train, plastic, sphere],   shape: sphere,   size: [0.025],              material: abs}
  - {name: pla_cube_50,             tags: [train, plastic, box],      shape: box,      size: [0.05, 0.05, 0.05],   material: pla}
  - {name: pp_cylinder_30x70,       tags: [train, plastic, cylinder], shape: cylinder, size: [0.03, 0.07],         material: pp}
  - {name: ldpe_cone_20x70,         tags: [train, plastic, cone],     shape: cone,     size: [0.02, 0.07],         material: ldpe}
  - {name: nylon_capsule_20x50,     tags: [train, plastic, capsule],  shape: capsule,  size: [0.02, 0.05],         material: nylon}
  - {name: pmma_prism_50x60,        tags: [train, plastic, prism],    shape: prism,    size: [0.05, 0.06],         material: pmma}
  - {name: pom_cylinder_20x40,      tags: [train, plastic, cylinder], shape: cylinder, size: [0.02, 0.04],         material: pom}
  - {name: pc_box_60x35x25,         tags: [train, plastic, box],      shape: box,      size: [0.06, 0.035, 0.025], material: pc}
  - {name: abs_cone_24x80,          tags: [train, plastic, cone],     shape: cone,     size: [0.024, 0.08],        material: abs}
  - {name: pp_sphere_30,            tags: [train, plastic, sphere],   shape: sphere,   size: [0.03],               material: pp}
  # =============================================================================== train: rubbers
  - {name: nr_sphere_30,            tags: [train, rubber, sphere, lift], shape: sphere, size: [0.03],          material: natural_rubber}
  - {name: neoprene_box_40x40x30,   tags: [train, rubber, box],      shape: box,      size: [0.04, 0.04, 0.03],  material: neoprene}
  - {name: silicone_cylinder_25x50, tags: [train, rubber, cylinder], shape: cylinder, size: [0.025, 0.05],       material: silicone}
  - {name: epdm_cone_20x70,         tags: [train, rubber, cone],     shape: cone,     size: [0.02, 0.07],        material: epdm}
  - {name: nbr_capsule_18x40,       tags: [train, rubber, capsule],  shape: capsule,  size: [0.018, 0.04],       material: nbr}
  - {name: pu_prism_35x50,          tags: [train, rubber, prism],    shape: prism,    size: [0.035, 0.05],       material: polyurethane}
  - {name: butyl_cylinder_20x60,    tags: [train, rubber, cylinder], shape: cylinder, size: [0.02, 0.06],        material: butyl}
  - {name: silicone_sphere_20,      tags: [train, rubber, sphere],   shape: sphere,   size: [0.02],              material: silicone}
  - {name: nr_cone_22x80,           tags: [train, rubber, cone],     shape: cone,     size: [0.022, 0.08],       material: natural_rubber}
  - {name: pu_box_50x30x30,         tags: [train, rubber, box],      shape: box,      size: [0.05, 0.03, 0.03],  material: polyurethane}
  # =============================================================================== unseen
  - name: ceramic_cup               # solid body + handle; grasped across the 60 mm body
    tags: [unseen, ceramic, compound]
    parts:
      - {shape: cylinder, size: [0.03, 0.08],         material: porcelain, offset: [0.0, 0.0, 0.0]}
      - {shape: box,      size: [0.01, 0.02, 0.05],   material: porcelain, offset: [0.035, 0.0, 0.0]}
  - {name: leather_ball,            tags: [unseen, leather, sphere], shape: sphere, size: [0.03],         material: leather}
  - {name: metal_prism_block,       tags: [unseen, metal, prism],    shape: prism,  size: [0.04, 0.05],   material: steel}
  - {name: plastic_cone,            tags: [unseen, plastic, cone],   shape: cone,   size: [0.022, 0.075], material: pet}
  - name: irregular_rubber_part     # convex irregular polyhedron, about 38 x 31 x 34 mm
    tags: [unseen, rubber, mesh]
    shape: mesh
    mesh: meshes/irregular_rubber.obj
    scale: [1.0, 1.0, 1.0]
    material: neoprene
  # =============================================================================== stress (mixed materials)
  - name: mug_like_part             # ceramic-leather; grasped across the 60 mm body
    tags: [stress, compound]
    parts:
      - {shape: cylinder, size: [0.03, 0.08],       material: porcelain, offset: [0.0, 0.0, 0.0]}
      - {shape: box,      size: [0.01, 0.02, 0.05], material: leather,   offset: [0.035, 0.0, 0.0]}
  - name: rubber_sleeved_bar        # metal-rubber; steel bar ends, 30 mm rubber grip in the middle
    tags: [stress, compound]
    parts:
      - {shape: cylinder, size: [0.01, 0.04],  material: steel, offset: [0.0, 0.0, -0.045]}
      - {shape: cylinder, size: [0.015, 0.05], material: nbr,   offset: [0.0, 0.0, 0.0]}
      - {shape: cylinder, size: [0.01, 0.04],  material: steel, offset: [0.0, 0.0, 0.045]}
  - name: wood_mallet               # wood-metal; heavy steel head on a 24 mm oak handle (grasp the handle)
    tags: [stress, compound]
    parts:
      - {shape: box, size: [0.03, 0.06, 0.03],   material: steel, offset: [0.0, 0.0, 0.055]}
      - {shape: box, size: [0.024, 0.024, 0.08], material: oak,   offset: [0.0, 0.0, 0.0]}
  - name: glass_crystal_on_rubber   # glass-rubber; convex glass crystal (mesh) on a silicone base
    tags: [stress, compound, mesh]
    parts:
      - {shape: mesh, mesh: meshes/crystal.obj, scale: [1.0, 1.0, 1.0], material: glass, offset: [0.0, 0.0, 0.0]}
      - {shape: cylinder, size: [0.014, 0.01], material: silicone, offset: [0.0, 0.0, -0.0271]}
  - name: rubber_footed_pebble      # plastic-rubber; flattened ABS pebble (mesh) on an EPDM foot
    tags: [stress, compound, mesh]
    parts:
      - {shape: mesh, mesh: meshes/pebble.obj, scale: [1.0, 1.0, 1.0], material: abs, offset: [0.0, 0.0, 0.0]}
      - {shape: cylinder, size: [0.015, 0.008], material: epdm, offset: [0.0, 0.0, -0.0136]}
  # =============================================================================== task objects
  - {name: glass_ball,  tags: ["task:slippery_vibration", glass, sphere], shape: sphere,   size: [0.02],             material: glass}
  - {name: square_peg,  tags: ["task:peg_in_hole", metal, box],           shape: box,      size: [0.02, 0.02, 0.06], material: aluminium}
  - {name: round_peg,   tags: ["task:peg_in_hole", metal, cylinder],      shape: cylinder, size: [0.01, 0.06],       material: aluminium}
