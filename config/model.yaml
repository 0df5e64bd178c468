# skiacl model parameters: the planar skier (7 segments, 16 muscles) on two 9-segment skis.
#
# Every leaf is {value, unit, source}. "source" names a public source, or starts with
# "[estimate]:" followed by the reasoning. Tables carry one unit map and one source for all rows.
# Validated against config/schema/model.schema.json (ranges, types, unknown keys refused).
# Abbreviations used in sources:
#   gait2d  = van den Bogert, Blana & Heinrich 2011 (Procedia IUTAM 2:297-316) and the gait2d
#             reference manual (van den Bogert 2010); the same numbers in csu-hmc/gait2d
#             (examples/example_constants.yml) and BioMAC-Sim-Toolbox gait2dc_par.xls.
#   paper   = Heinrich, Mössner, van den Bogert, Nachbauer et al. 2019, CMBBE 22(1):3-10.
#   spec    = docs/method/estimates.md, "Ranges of the estimates" (the range each [estimate] was chosen in; "spec 2" is its section 2).

environment:
  gravity: {value: 9.81, unit: m/s^2, source: "standard gravity (rounded)"}
  slope: {value: 27.8, unit: deg, source: "paper (slope inclination of the landing area)"}
  air_density: {value: 1.0, unit: kg/m^3, source: "[estimate]: ISA density at about 2000 m altitude"}
  drag_area: {value: 0.25, unit: m^2, source: "[estimate]: c_d*A of a downhill racer in a landing posture; Kaps, Nachbauer & Mössner 1996 measured drag areas of this order"}

body:
  mass: {value: 90.0, unit: kg, source: "[estimate]: downhill racers typically weigh 85-95 kg (spec 1.2); mid value"}
  height: {value: 1.80, unit: m, source: "[estimate]: gait2d reference height, typical for male racers"}
  reference_mass: {value: 75.0, unit: kg, source: "gait2d (segment table is for 75 kg)"}
  reference_height: {value: 1.80, unit: m, source: "gait2d (segment table is for 1.80 m)"}

# Segment table for the reference body (scaled to body.mass and body.height by the gait2d rule:
# masses x m/75, lengths x H/1.8, inertias x (m/75)(H/1.8)^2). Frames: origin at the proximal joint,
# X anterior, Y up in neutral standing. Trunk = head, arms and trunk (HAT), origin at the hip.
segments:
  units: {mass: kg, inertia: kg m^2, com_x: m, com_y: m, length: m}
  source: "gait2d (Winter anthropometry)"
  table:
    trunk: {mass: 50.85, inertia: 3.1777, com_x: 0.0, com_y: 0.3155, length: 0.0}
    thigh: {mass: 7.5, inertia: 0.1522, com_x: 0.0, com_y: -0.1910, length: 0.4410}
    shank: {mass: 3.4875, inertia: 0.0624, com_x: 0.0, com_y: -0.1917, length: 0.4428}
    foot: {mass: 1.0875, inertia: 0.0184, com_x: 0.0768, com_y: -0.0351, length: 0.2736}

boot:
  mass: {value: 2.0, unit: kg, source: "[estimate]: one race boot shell and liner, about 2 kg (spec 2)"}
  inertia: {value: 0.02, unit: kg m^2, source: "[estimate]: 2 kg spread over a 0.3 m x 0.3 m shell, about its CoM"}
  com_x: {value: 0.05, unit: m, source: "[estimate]: boot CoM slightly anterior of the ankle, in the foot frame"}
  com_y: {value: 0.0, unit: m, source: "[estimate]: boot CoM at ankle height (shell surrounds ankle and lower shank)"}
  ankle_to_ski_base: {value: 0.145, unit: m, source: "[estimate]: gait2d ankle height 0.070 m + boot sole 0.025 m + FIS maximum stand height 0.050 m (ski base to boot sole)"}
  neutral_angle: {value: 15.0, unit: deg, source: "[estimate]: forward lean of a race boot shaft, 13-17 deg; ankle dorsiflexion at which the boot exerts no moment"}
  play_forward: {value: 3.0, unit: deg, source: "[estimate]: a few degrees of free play before the shell resists forward flexion (spec 2)"}
  play_rearward: {value: 2.0, unit: deg, source: "[estimate]: the rear spoiler engages almost at once"}
  stiffness_forward: {value: 800.0, unit: N m/rad, source: "[estimate]: race boot forward flex, spec range 300-1000 N m/rad"}
  stiffness_rearward: {value: 5000.0, unit: N m/rad, source: "[estimate]: rear spoiler, spec range 2000-10000 N m/rad (Eberle et al. 2017 varied it)"}
  transition: {value: 1.0, unit: deg, source: "[estimate]: width of the smooth onset of the boot springs; small against the play so the boot is nearly moment-free at its neutral angle (about 10 N m there)"}
  damping: {value: 2.0, unit: N m s/rad, source: "[estimate]: viscous losses of shell and liner; a small fraction of the stiffness"}

ski:
  n_segments: {value: 9, unit: "1", source: "paper (9 rigid segments per ski; the boot is fixed on the middle one)"}
  length: {value: 2.15, unit: m, source: "[estimate]: FIS downhill minimum 2.18 m (men) / 2.10 m (women); spec 2"}
  mount_offset: {value: 0.07, unit: m, source: "[estimate]: centre of the binding segment under the mid-sole of the boot, 0.07 m anterior of the ankle"}
  mass: {value: 2.5, unit: kg, source: "[estimate]: ski alone, spread uniformly over its segments (spec: 3.5-5 kg with plate and binding)"}
  binding_mass: {value: 1.5, unit: kg, source: "[estimate]: binding and plate, on the binding segment (spec: 3.5-5 kg per ski in all)"}
  hinge_damping_time: {value: 0.03, unit: s, source: "[estimate]: hinge damping = this time x hinge stiffness; light structural damping, spec 0.02-0.05 s"}
  # Bending stiffness EI along the ski, s = 0 at the tail, s = 1 at the tip; piecewise linear.
  bending_stiffness:
    units: {s: "1", EI: N m^2}
    source: "[estimate]: typical measured ski profiles: 150-400 N m^2 under the binding, 20-80 N m^2 near tip and tail (spec 2)"
    table:
      - {s: 0.0, EI: 50.0}
      - {s: 0.2, EI: 150.0}
      - {s: 0.4, EI: 300.0}
      - {s: 0.5, EI: 320.0}
      - {s: 0.6, EI: 300.0}
      - {s: 0.8, EI: 150.0}
      - {s: 1.0, EI: 50.0}

snow:
  points_per_segment: {value: 2, unit: "1", source: "[estimate]: two contact points per ski segment, at its quarter points (36 in all)"}
  stiffness: {value: 30000.0, unit: N/m, source: "[estimate]: per contact point, spec range 1e4-1e5 N/m; lower half because compacted snow yields under landing loads"}
  damping: {value: 0.3, unit: s/m, source: "[estimate]: Hunt-Crossley coefficient 1.5(1-e)/v for restitution e close to 0 (snow is plastic) at a 5 m/s impact"}
  depth_smoothing: {value: 0.001, unit: m, source: "[estimate]: width of the smooth positive part of penetration; keeps the force C-infinity, < 20 N per point at zero penetration"}
  velocity_smoothing: {value: 0.01, unit: "1", source: "[estimate]: width of the smooth positive part of the damping factor (1 - c*v), prevents pulling forces"}
  friction: {value: 0.05, unit: "1", source: "[estimate]: kinetic ski-snow friction 0.02-0.1 (spec 2; Kaps, Nachbauer & Mössner 1996)"}
  friction_velocity: {value: 0.1, unit: m/s, source: "[estimate]: velocity scale of the smooth Coulomb law F = -mu Fn v/sqrt(v^2+v0^2); far below racing speeds"}

joints:
  # Range of motion in the gait2d sign convention (hip flexion +, knee flexion -, ankle dorsiflexion +).
  hip_min: {value: -30.0, unit: deg, source: "gait2d manual"}
  hip_max: {value: 160.0, unit: deg, source: "gait2d manual"}
  knee_min: {value: -160.0, unit: deg, source: "gait2d manual"}
  knee_max: {value: 5.0, unit: deg, source: "gait2d manual"}
  ankle_min: {value: -60.0, unit: deg, source: "gait2d manual"}
  ankle_max: {value: 60.0, unit: deg, source: "gait2d manual"}
  limit_stiffness: {value: 5000.0, unit: N m/rad, source: "gait2d manual"}
  limit_smoothing: {value: 2.0, unit: deg, source: "gait2d manual (phi0)"}
  damping: {value: 0.1, unit: N m s/rad, source: "gait2d manual"}

muscles:
  units: {fmax: N, lceopt: m, width: "1", peeslack: "1 (x lceopt)", seeslack: m, l0: m, d_hip: m, d_knee: m, d_ankle: m}
  source: "gait2d muscle table (same in gait2dc_par.xls); moment arms positive when the muscle rotates the distal segment counter-clockwise"
  table:
    iliopsoas: {fmax: 1500.0, lceopt: 0.102, width: 1.298, peeslack: 1.2, seeslack: 0.142, l0: 0.248, d_hip: 0.050, d_knee: 0.0, d_ankle: 0.0}
    glutei: {fmax: 3000.0, lceopt: 0.200, width: 0.625, peeslack: 1.2, seeslack: 0.157, l0: 0.271, d_hip: -0.062, d_knee: 0.0, d_ankle: 0.0}
    hamstrings: {fmax: 3000.0, lceopt: 0.104, width: 1.197, peeslack: 1.2, seeslack: 0.334, l0: 0.383, d_hip: -0.072, d_knee: -0.034, d_ankle: 0.0}
    rectus_femoris: {fmax: 1200.0, lceopt: 0.081, width: 1.443, peeslack: 1.4, seeslack: 0.398, l0: 0.474, d_hip: 0.034, d_knee: 0.050, d_ankle: 0.0}
    vasti: {fmax: 7000.0, lceopt: 0.093, width: 0.627, peeslack: 1.4, seeslack: 0.223, l0: 0.271, d_hip: 0.0, d_knee: 0.042, d_ankle: 0.0}
    gastrocnemius: {fmax: 3000.0, lceopt: 0.055, width: 0.888, peeslack: 1.2, seeslack: 0.420, l0: 0.487, d_hip: 0.0, d_knee: -0.020, d_ankle: -0.053}
    soleus: {fmax: 4000.0, lceopt: 0.055, width: 1.039, peeslack: 1.2, seeslack: 0.245, l0: 0.284, d_hip: 0.0, d_knee: 0.0, d_ankle: -0.053}
    tibialis_anterior: {fmax: 2500.0, lceopt: 0.082, width: 0.442, peeslack: 1.2, seeslack: 0.317, l0: 0.381, d_hip: 0.0, d_knee: 0.0, d_ankle: 0.037}

muscle_common:
  fmax_scale: {value: 1.0, unit: "1", source: "[estimate]: gait2d strengths (75 kg adult) used unscaled; racers are stronger, so this is a variable for sweeps"}
  hill_a: {value: 0.25, unit: "1", source: "gait2d manual (Hill constant A)"}
  gmax: {value: 1.5, unit: "1", source: "gait2d manual (eccentric force ratio)"}
  vmax: {value: 10.0, unit: lceopt/s, source: "gait2d manual"}
  kpee: {value: 1.0, unit: fmax/lceopt^2, source: "gait2d manual"}
  umax: {value: 0.04, unit: "1", source: "gait2d manual (SEE strain at Fmax)"}
  k_linear: {value: 0.01, unit: fmax/m, source: "gait2d code (small linear term of PEE and SEE)"}
  damping: {value: 0.01, unit: fmax/(lceopt/s), source: "[estimate]: gait2d uses 0.001; 0.01 (the default fibre damping of early OpenSim Moco DeGrooteFregly2016Muscle versions) keeps the contraction dynamics of inactive muscles (time constant ~ beta Lceopt / tendon stiffness) from being far stiffer than the midpoint rule resolves at 10 ms steps; measured on OP_ref over the impact window: 329 instead of 760 IPOPT iterations. A numerical choice, to be checked by a sweep"}
  tact: {value: 0.010, unit: s, source: "gait2dc (activation time constant, He et al. 1991 form)"}
  tdeact: {value: 0.030, unit: s, source: "gait2dc (deactivation time constant)"}
  elastic_smoothing: {value: 0.001, unit: "1 (x slack length)", source: "[estimate]: width of the smooth positive part of PEE and SEE elongation, relative to their slack lengths"}
  velocity_smoothing: {value: 0.01, unit: lceopt/s, source: "[estimate]: width of the smooth blend between the shortening and lengthening branches of the force-velocity curve"}

acl:
  # Knee angles in degrees of flexion (positive). Each function is a least-squares polynomial
  # through its table (degree given), so it is smooth.
  patellar_tendon_angle:
    units: {knee: deg, angle: deg}
    source: "van Eijden et al. 1985 (digitised, spec 3); positive pulls the tibia anteriorly; Nunley et al. 2003 found it linear"
    degree: 1
    table:
      - {knee: 0, angle: 20.62}
      - {knee: 10, angle: 19.19}
      - {knee: 20, angle: 15.88}
      - {knee: 30, angle: 13.74}
      - {knee: 40, angle: 11.61}
      - {knee: 50, angle: 8.29}
      - {knee: 60, angle: 4.98}
      - {knee: 70, angle: 1.90}
      - {knee: 80, angle: -1.90}
      - {knee: 90, angle: -6.64}
      - {knee: 100, angle: -9.72}
      - {knee: 110, angle: -13.74}
      - {knee: 120, angle: -17.30}
  patellar_tendon_ratio:
    units: {knee: deg, ratio: "1 (F_PT / F_quadriceps)"}
    source: "Buff, Jones & Hungerford 1988 (J Biomech 21:17, 8 cadaver knees): quadriceps/patellar-tendon force ratio 0.86 at 10 deg and 1.55 at 70 deg, i.e. F_PT/F_Q 1.16 and 0.65 (abstract; the in-between values not read); > 1 below about 20 deg also in vivo (Sheehan group, dynamic MRI). [estimate]: held at 1.16 down to 0 deg, 0.62 at 90 and 0.60 at 120 deg (spec 3: 0.6-0.7 at 90 deg). Version 0.3.0 used 1.0 at 0-30 deg, 0.85 at 60 deg (no source)"
    degree: 2
    table:
      - {knee: 0, ratio: 1.16}
      - {knee: 10, ratio: 1.16}
      - {knee: 70, ratio: 0.65}
      - {knee: 90, ratio: 0.62}
      - {knee: 120, ratio: 0.60}
  hamstring_angle:
    units: {knee: deg, angle: deg}
    source: "[estimate]: 5-10 deg to the tibial axis near extension rising to 50-70 deg at 90 deg (spec 3)"
    degree: 1
    table:
      - {knee: 0, angle: 7.5}
      - {knee: 90, angle: 60.0}
  gastrocnemius_angle:
    units: {knee: deg, angle: deg}
    source: "[estimate]: gastrocnemius heads run nearly along the tibia, pulling the femoral condyles posteriorly (an anterior tibial shear); 10 deg in extension to 20 deg at 90 deg"
    degree: 1
    table:
      - {knee: 0, angle: 10.0}
      - {knee: 90, angle: 20.0}
  acl_elevation_angle:
    units: {knee: deg, angle: deg}
    source: "[estimate]: ACL elevation against the tibial plateau about 45-55 deg near extension, about 30 deg at 90 deg (spec 3)"
    degree: 1
    table:
      - {knee: 0, angle: 50.0}
      - {knee: 90, angle: 30.0}
  tibial_slope: {value: 8.0, unit: deg, source: "lateral radiographs: 8.2 +- 2.8 deg (Hudek et al. 2009, Clin Orthop Relat Res, 100 knees), 6.75 +- 3.18 deg, range 0-17 (Mas Matas et al. 2021, 416 knees); MRI gives 3-5 deg in men (Hudek et al. 2011); the radiographic mean is the value a single sagittal plateau stands for. Sensitivity range 5-11 deg (+-1 SD)"}
  slope_compression: {value: contact, unit: "-", source: "which compression the tibial-slope term uses: 'contact' = net joint compression plus the muscles' axial components (statics of the tibia: the plateau carries the whole contact force; the model family of Kernozek & Ragan 2008 / Kernozek et al. 2012 varies the slope as a parameter of the same term), 'net' = the net (inverse-dynamics) compression only, the shear of the joint reaction resolved along a sloped plateau (the form the Heinrich et al. 2018 BJSM abstract's 'knee muscle forces and the shear component of the knee joint reaction force' also admits); 'none' drops the term. The equations of Kernozek & Ragan 2008, Laughlin 2011 and Weinhandl 2013/14 could not be read in full (issue 12 note)"}
  force_smoothing: {value: 2.0, unit: N, source: "[estimate]: width of the smooth positive parts of shear and compression; about 1.6 N of ACL force remains when the knee is unloaded"}
