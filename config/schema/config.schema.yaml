$schema: "https://json-schema.org/draft/2020-12/schema"
title: skiacl study configuration
description: >-
  Study configuration, validated by workflow/rules/common.smk with
  snakemake.utils.validate (defaults are filled in; nested objects carry default {} so their
  defaults are filled in too). Unknown keys are refused.
type: object
additionalProperties: false
properties:
  model_parameters:
    description: >-
      Model parameter file, relative to the working directory; validated against
      config/schema/model.schema.json when the workflow is parsed.
    type: string
    minLength: 1
    default: config/model.yaml
  model_overrides:
    description: >-
      Dotted keys of the loaded model parameters and their new values for this study
      (skiacl.config.load_model_params overrides); validated like the file itself.
    type: object
    default: {}
    propertyNames:
      pattern: "^[A-Za-z0-9_]+(\\.[A-Za-z0-9_]+)*$"
  recording:
    description: The recorded reference landing tracked by OP_ref.
    type: object
    default: {}
    additionalProperties: false
    properties:
      path:
        description: >-
          Recording in the project's format (CSV + JSON side-car) or OpenSim .mot/.sto. The
          default is the SYNTHETIC demonstration recording shipped with the project.
        type: string
        minLength: 1
        default: data/recordings/synthetic_landing.csv
      preset:
        description: >-
          column preset of an OpenSim .mot/.sto (skiacl.data.opensim, signs and sources in its
          docstring): gait2392, rajagopal2015 or moco (path-style /jointset/<joint>/<coord>/value);
          null = the file uses the recording's own names (or the side-car's "preset")
        enum: [gait2392, rajagopal2015, moco, null]
        default: null
      columns:
        description: >-
          column map of an OpenSim file, file column -> recording column ("-name" negates, null
          drops), merged over the preset's; every key must be a column of the file. Columns no
          map names are dropped and listed in the log
        type: object
        default: {}
        additionalProperties:
          anyOf:
            - type: "null"
            - enum: [time, hip_x, hip_y, trunk, hip_r, knee_r, ankle_r, hip_l, knee_l, ankle_l,
                     -hip_x, -hip_y, -trunk, -hip_r, -knee_r, -ankle_r, -hip_l, -knee_l, -ankle_l,
                     pelvis_tx, pelvis_ty, pelvis_tilt, lumbar_extension, -pelvis_tx, -pelvis_ty,
                     -pelvis_tilt, -lumbar_extension]
          x-expected: "a recording column (time, hip_x, ..., ankle_l), a ground-frame column (pelvis_tx, pelvis_ty, pelvis_tilt, lumbar_extension), optionally prefixed with '-', or null"
      frame:
        description: >-
          where the file's positions and trunk angle live: slope (the recording's own frame) or
          ground (OpenSim's horizontal ground frame, transformed to the slope frame; see
          skiacl.data.opensim)
        type: object
        default: {}
        additionalProperties: false
        properties:
          kind: {enum: [slope, ground], default: slope}
          slope_deg:
            description: "slope angle between ground x and the snow surface (deg); null = the model's environment.slope"
            type: [number, "null"]
            minimum: 0
            maximum: 60
            default: null
          origin_m:
            description: "a point of the snow surface in ground coordinates (m)"
            type: array
            items: {type: number}
            minItems: 2
            maxItems: 2
            default: [0.0, 0.0]
          hip_offset_m:
            description: >-
              hip joint centre in the pelvis frame (m, x forward, y up); null = the preset's
              (gait2392 [-0.0707, -0.0661], rajagopal2015 [-0.056276, -0.07849], from the
              models' hip_r joint location)
            type: [array, "null"]
            items: {type: number}
            minItems: 2
            maxItems: 2
            default: null
      resample_hz:
        description: >-
          rate (Hz) onto which an OpenSim file with non-uniform time (e.g. a Moco solution on a
          graded mesh) is resampled by linear interpolation; null = the file's mean rate
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
  ocp:
    description: >-
      Optimal-control settings (skiacl.ocp.settings.OcpSettings). Times in s, lengths in m,
      angles in deg, forces in N.
    type: object
    default: {}
    additionalProperties: false
    properties:
      mesh_step: {type: number, exclusiveMinimum: 0, maximum: 0.05, default: 0.01,
                  description: "collocation step h (s)"}
      mesh_fine_step:
        description: >-
          step on the touchdown window (s); null = uniform mesh. Must be less than mesh_step
          (checked with it when the config is parsed: the graded mesh ignores a step at or above
          mesh_step); it need not divide mesh_step, since each part of the mesh is divided into a
          whole number of equal intervals. Default null: with 2.5 ms on the window OP_ref did not
          converge within 750 iterations on the synthetic landing (uniform 10 ms: 1287 iterations).
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
      mesh_fine_window:
        description: "the refined window [before, after] the recording's touchdown (s)"
        type: array
        items: {type: number, minimum: 0}
        minItems: 2
        maxItems: 2
        default: [0.03, 0.1]
      reference_after_touchdown: {type: number, exclusiveMinimum: 0, default: 0.4,
                                  description: "OP_ref (and OP_per) horizon end T after the recording's touchdown (s)"}
      reference_before_touchdown:
        description: "OP_ref start before the recording's touchdown (s); null = the recording's start"
        type: [number, "null"]
        exclusiveMinimum: 0
        default: 0.15
      sigma:
        type: object
        default: {}
        additionalProperties: false
        description: "tracking scale sigma_i of J1 per tracked coordinate (m for the hip position, deg for angles)"
        properties:
          hip_x: {type: number, exclusiveMinimum: 0, default: 0.02}
          hip_y: {type: number, exclusiveMinimum: 0, default: 0.02}
          trunk: {type: number, exclusiveMinimum: 0, default: 2.0}
          hip: {type: number, exclusiveMinimum: 0, default: 2.0}
          knee: {type: number, exclusiveMinimum: 0, default: 2.0}
          ankle: {type: number, exclusiveMinimum: 0, default: 2.0}
      w_mus: {type: number, minimum: 0, default: 1.0, description: "weight of the mean squared activation J2"}
      touchdown_threshold: {type: number, exclusiveMinimum: 0, default: 10.0,
                            description: "binding-segment normal force defining touchdown (N)"}
      t1_before_touchdown: {type: number, exclusiveMinimum: 0, default: 0.1,
                            description: "perturbation time t1 before the reference touchdown (s)"}
      t1_alignment:
        enum: [mesh, nearest_node]
        default: mesh
        description: >-
          how t1 becomes a study-mesh node: mesh = a node inserted into OP_ref's mesh (and OP_ref
          solved again) at the reported OP_ref's touchdown - t1_before_touchdown;
          nearest_node = the nearest node (up to half a step off). [estimate]: the paper defines t1 by
          the touchdown, not by the mesh; nearest_node moved t1 by 10 ms between the 20 and 10 ms
          meshes (bench/results/mesh_convergence.json)
      t1_alignment_tolerance:
        type: number
        exclusiveMinimum: 0
        default: 0.001
        description: >-
          offset of t1 from its target (s) above which a node is inserted there. [estimate]:
          1 ms, ten times the change of OP_ref's touchdown between the 10 and 5 ms meshes (0.1 ms)
      fix_velocities_at_t1: {type: boolean, default: true}
      fix_ski_shape_at_t1: {type: boolean, default: true}
      fix_muscle_states_at_t1: {type: boolean, default: false,
                                description: "OP_per: fibre lengths and activations at t1 fixed to the reference's (unshifted)"}
      match_muscle_states_at_t1:
        type: boolean
        default: true
        description: >-
          OP_per: the muscle states at t1 follow from the reference's instead of being free:
          activations fixed to the reference's (activation cannot jump at t1), fibre lengths shifted
          with the muscle-tendon lengths of the perturbed posture so that every tendon keeps the
          reference's length and force (the perturbation is one of posture, not of muscle state).
          Default true since 0.5.0: with free muscle states (false, 0.4.0) the solver started
          muscles at full activation at t1, e.g. both vasti at 1.0 and 8 kN of quadriceps force in
          the first interval, 2.6-4.1 kN of ACL force in the air (landing 1 of seed 1, 20 ms; 294 N
          with matched states). fix_muscle_states_at_t1 (fixed to the reference's, unshifted) takes
          precedence
      homotopy_steps: {type: integer, minimum: 1, default: 2,
                       description: "fallback: solve eps/K, 2eps/K, ..., eps when the warm start fails"}
      per_guess:
        enum: [kinematic, ramp]
        default: kinematic
        description: >-
          OP_per warm start from the reference: "kinematic" (perturbation in absolute segment
          angles, the legs' part fading out by touchdown so the skis land flat; fibre lengths
          keep the reference's tendon lengths) or "ramp" (perturbation fading linearly to 0 at T)
      warm_start_from:
        enum: [op_per_0, reference]
        default: reference
        description: >-
          what the study's own path of OP_per(eps) (the branch) starts from: "reference"
          (OP_ref's trajectory with the per_guess offsets, primal only, IPOPT's cold start;
          the default since 0.12.0: it reached a lower J2 than "op_per_0" on most landings that
          certification compared, bench/results/certify_band.json, default_study/ and
          study_cost_branch.json) or "op_per_0" (the unperturbed landing solved once with
          OP_per's objective, primal and dual values, stored in the reference file; the
          default of 0.4.0-0.11.0). OP_per(0) is solved in the reference job either way: the
          kinematic and adaptive starts of the audit and certification start from it
      reference_initial_velocity:
        enum: [state, ballistic, free]
        default: state
        description: >-
          OP_ref's kinematic state at t0 besides the recorded hip position (the paper's
          condition): "state" fixes the hip velocity to a least-squares ballistic fit of the
          recorded flight phase and the trunk and joint angles and rates to the low-pass
          filtered recording, so the centre of mass flies the recorded path and the simulated
          landing is as hard as the recorded one; "ballistic" fixes the hip velocity only (the
          solver then swings the legs at t0 and slows the centre of mass to -3.4 instead of
          -4.0 m/s); "free" fixes nothing more (version 0.3.0: it landed 60 ms late, as if from
          a normal velocity of 2.9 instead of 4.1 m/s)
      reference_muscle_steady_start:
        type: boolean
        default: true
        description: >-
          OP_ref's muscles start in a steady state: fibre lengths and activations constant over
          the first interval (lce' = 0, a' = 0 at t0). false = free initial muscle states
          (version 0.3.0: a 5 kN gastrocnemius transient in flight, ACL force 4.5 kN at t0)
      guess_cutoff_hz: {type: number, exclusiveMinimum: 0, default: 8.0,
                        description: "low-pass cutoff of the recording for OP_ref's initial guess (Hz)"}
      ipopt:
        description: "IPOPT options for OP_ref (and OP_per unless overridden in ipopt_per)"
        type: object
        default: {}
      ipopt_per:
        description: >-
          IPOPT options that differ for OP_per (OP_per(0) and every landing), merged over the
          built-in {mumps_pivot_order: 5}: METIS's ordering, 0.77x the CPU of AMF's (2) per landing
          on 30 landings, with OP_per(0) at a 22 % lower J2 (bench/results/ipopt_levers.json)
        type: object
        default: {}
      ipopt_warm:
        description: >-
          IPOPT options added for OP_per(eps) warm-started from OP_per(0) (warm_start_from:
          op_per_0); merged over the built-in defaults (warm_start_init_point yes, mu_init 1e-4,
          warm-start pushes 1e-6)
        type: object
        default: {}
      extra_starts:
        type: array
        default: []
        items:
          oneOf:
            - {type: object}
            - {enum: [reference, adaptive]}
          x-expected: "a mapping of IPOPT options or one of 'reference', 'adaptive'"
        description: >-
          multi-start for OP_per ("lowest J2 over the study's path and K starts"): each entry is
          a set of IPOPT options (merged over OP_per's, solved from the study's own warm start),
          "adaptive" (the same with mu_strategy adaptive) or "reference" (a cold start from
          OP_ref's trajectory, the audit's reference start); every landing is solved again from
          each, and the successful solve with the lowest J2 is kept (OP_per has several local
          optima). [] = one start. Each entry costs one more solve: measured on the paper config
          (bench/results/audit.json) [reference, adaptive] costs 3.7x the CPU of one start
      base_starts:
        type: array
        default:
          - {mumps_pivot_order: 2}
          - {mumps_pivot_order: 0}
          - {mu_strategy: adaptive}
          - {mu_init: 0.01}
        items: {type: object}
        x-expected: "a list of mappings of IPOPT options"
        description: >-
          more starts of OP_per(0), the unperturbed landing every landing is warm-started from:
          each entry is a set of IPOPT options merged over OP_per's, solved from the same cold
          start (OP_ref's trajectory); the converged solve with the lowest J2 is kept, and
          reference.json lists them all. OP_per(0) has several local optima, and which start
          finds the lowest depends on the reference: on three references of the same recording
          OP_per's own options were lowest on two, mu_init 1e-2 on the third, 18 % below them
          (bench/results/op_per_0_starts*.json). The default: AMF's and AMD's orderings, the
          adaptive barrier and a larger initial barrier, about 15 s each. [] = one solve with
          OP_per's options
      continuation:
        description: >-
          predictor-corrector continuation of OP_per(eps) from OP_per(0) along s*eps, s: 0 -> 1
          (skiacl.ocp.continuation): each step predicted with the solution's tangent dz*/deps
          (computed once with the reference, primal and dual, clipped to the bounds) and
          corrected by IPOPT warm-started from it; a failed corrector halves the step;
          when s cannot reach 1 the landing falls back to the warm start and homotopy (recorded in
          its attempts). Defines the landing's solution as the local optimum on the branch
          connected to OP_per(0)
        type: object
        additionalProperties: false
        default: {}
        properties:
          enabled: {type: boolean, default: false, description: "follow the branch from OP_per(0)"}
          initial_step: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5,
                         description: "first step in s (1: one predicted step to eps)"}
          min_step:
            type: number
            exclusiveMinimum: 0
            maximum: 1
            default: 0.25
            description: >-
              smallest step in s; a failed corrector below it gives up the branch. At most
              initial_step (checked with it when the config is parsed)
          max_steps: {type: integer, minimum: 1, default: 4,
                      description: "most corrector solves per landing (failed ones included)"}
          grow: {type: boolean, default: false, description: "double the step again after an accepted step"}
          ipopt:
            type: object
            default: {}
            description: >-
              IPOPT options of the corrector, merged over OP_per's warm-start options (a small
              barrier, {mu_init: 1e-6, max_iter: 300} with steps down to 1/8, reached s = 1 on 1
              of 6 paper-config landings at 3.2x today's CPU; the warm-start options with two steps
              of 1/2 on 6 of 6 at 1.95x: docs/performance.md)
      refinement:
        description: >-
          impact-adaptive mesh refinement of every OP_per landing (skiacl.ocp.refine): solved on
          the study mesh (level 0), then on meshes that divide the study intervals inside a window
          around the landing's own IGC into fine_steps (graded by halves on either side), each
          warm-started from the level before (primal and dual), until the deciding peak ACL force
          and J2 change by at most tolerance between two levels. The last change of the peak is the
          landing's numerical error (its numerically_uncertain flag: the threshold within it)
        type: object
        additionalProperties: false
        default: {}
        properties:
          enabled: {type: boolean, default: false, description: "refine every landing around its IGC"}
          fine_steps:
            description: >-
              the window's step (s) of each refinement level, strictly decreasing; each the study
              step halved a whole number (>= 1) of times (checked when the config is parsed)
            type: array
            items: {type: number, exclusiveMinimum: 0}
            minItems: 1
            default: [0.005, 0.0025]
          window:
            description: >-
              refined window [before, after] the landing's IGC on the study mesh (s), widened outward
              to the study mesh's nodes. [estimate]: 40 ms before covers the IGC's shift between
              meshes (up to one 20 ms interval, bench/results/mesh_convergence.json); 80 ms after
              covers the ACL peak (10-30 ms after IGC, Heinrich et al. 2019) and the largest snow
              force, when the unsprung foot, boot and ski decelerate ([estimate]: 10-20 ms after
              contact; docs/method/refinement.md)
            type: array
            items: {type: number, minimum: 0}
            minItems: 2
            maxItems: 2
            default: [0.04, 0.08]
          tolerance:
            description: "largest relative change of the deciding peak and of J2 between the last two levels (1)"
            type: number
            exclusiveMinimum: 0
            default: 0.05
          peak_floor:
            description: >-
              N: each knee's peak change is relative to max(larger knee's peak, peak_floor). [estimate]: 5 % of the 2000 N
              threshold; a peak below it cannot approach the threshold within a 5 % change
            type: number
            minimum: 0
            default: 100.0
          warm_duals: {type: boolean, default: true,
                       description: "warm-start each level with the level before's multipliers (else primal only)"}
          level_ipopt: {type: object, default: {},
                        description: "IPOPT options of OP_per's refined levels, merged over OP_per's (and ipopt_warm's with warm_duals)"}
          cache_size: {type: integer, minimum: 1, default: 8,
                       description: "refined transcriptions kept built per process (one per distinct window)"}
          reference_t1_from_first_level:
            type: boolean
            default: true
            description: >-
              place OP_ref's t1 node from its first refined level's touchdown instead of the last
              level's: one solve on the finest mesh fewer. t1 is checked again on the finished
              reference and moved if it is further than t1_alignment_tolerance from its
              definition. With reference_warm_start the reference (OP_ref and OP_per(0)) was solved in 285 s instead of 458 s
              (bench/results/reference_levers.json); false: the first pass is refined to the last level
          reference_warm_start:
            type: boolean
            default: true
            description: >-
              start each of OP_ref's refined levels from the previous level's primal-dual
              solution with ocp.ipopt_warm's options (as OP_per's levels start), and the levels
              of its second pass (after t1's node is inserted) from the first pass's same
              levels; false: from the previous level's primal solution with OP_ref's cold
              options. Measured in one run: the reference (OP_ref and OP_per(0)) solved in 458 s instead of 794 s, OP_ref's
              objective within 1.1e-4 of the cold path's and its peaks within their error bars
              (bench/results/reference_levers.json)
          reference_window:
            enum: [horizon, impact]
            default: horizon
            description: >-
              what OP_ref's levels refine: horizon = every interval (OP_per's boundary conditions
              come from OP_ref at t1, in the air, and at T, after the landing: outside any impact
              window); impact = the window around OP_ref's touchdown only, as for a landing.
              [estimate]: with impact, OP_ref refined from 20 and from 10 ms differed by 0.18 in a
              muscle activation at t1 and by 2.5 deg in a joint angle at T
          envelope:
            description: >-
              stop refining a landing after level L when its class is settled within level L's
              mesh-error envelope (skiacl.ocp.envelope): the interval its deciding peak can still
              reach by the last level lies entirely below or above the decision band (the
              certification band with study.certify enabled, else the threshold alone). Its
              error bar is then the envelope (stored as such, error_envelope_level L), not a
              measured level change. Makes the shards' solves depend on the threshold and the
              band (they enter the shards' config hash)
            type: object
            additionalProperties: false
            default: {}
            properties:
              enabled: {type: boolean, default: true, description: "settle landings by the envelopes"}
              levels:
                description: >-
                  one envelope per level (0 = the study mesh, 1 = the first refined level, ...):
                  the peak (N) of that level can still rise by up[0] + up[1] P and fall by
                  down[0] + down[1] P by the last level, and J2 fall to j2_ratio of its value.
                  Measured by bench/refine_envelope.py (bench/results/refine_envelope.json): the
                  0.99 regression quantiles of the rise and fall over both knees of 224 landings
                  (level 0) and 220 (level 1) refined through every level of this mesh (the
                  200-landing study of version 0.6 and bench/results/mesh_convergence.jsonl),
                  rounded outwards (10 N, 0.01); j2_ratio the smallest J2_last / J2_L measured
                  (branches and certification starts), rounded down to 0.01. They hold for the
                  20 ms study mesh with fine_steps [0.005, 0.0025] only: refit for another mesh
                type: array
                items:
                  type: object
                  additionalProperties: false
                  required: [up, down]
                  properties:
                    up: {type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2}
                    down: {type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2}
                    j2_ratio: {type: number, exclusiveMinimum: 0, maximum: 1}
                default:
                  - {up: [1200.0, 0.13], down: [70.0, 0.53], j2_ratio: 0.61}
                  - {up: [210.0, 0.02], down: [40.0, 0.24], j2_ratio: 0.91}
              fitted_for:
                description: >-
                  the mesh the levels were measured on (ocp.mesh_step, refinement.fine_steps and
                  refinement.window): a study on another mesh with the envelope enabled is refused
                  when the config is read, since its levels' errors are not these
                type: object
                additionalProperties: false
                default: {mesh_step: 0.02, fine_steps: [0.005, 0.0025], window: [0.04, 0.08]}
                properties:
                  mesh_step: {type: number, exclusiveMinimum: 0}
                  fine_steps: {type: array, items: {type: number, exclusiveMinimum: 0}}
                  window: {type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2}
      derivatives:
        enum: [compiled, sx]
        default: compiled
        description: >-
          how IPOPT gets the constraint Jacobian and Lagrangian Hessian: "compiled" (one
          interval's derivatives generated as C, compiled once with gcc, cached by content hash,
          mapped over the mesh) or "sx" (CasADi's virtual machine on the whole expanded graph).
          Same NLP, same derivatives to rounding; "compiled" is faster per iteration
      codegen:
        description: "C compilation of the interval derivatives (derivatives: compiled)"
        type: object
        additionalProperties: false
        default: {}
        properties:
          cache_dir:
            type: [string, "null"]
            default: null
            description: "library cache; null: $SKIACL_CACHE or ~/.cache/skiacl"
          compiler: {type: string, minLength: 1, default: gcc}
          flags:
            type: array
            items: {type: string}
            default: ["-O1"]
  study:
    description: The Monte Carlo study around the reference landing (docs/method/study.md, Steps 2-4).
    type: object
    default: {}
    additionalProperties: false
    properties:
      n:
        description: >-
          number of perturbed landings (the paper has 1000). At most 1000000: each landing is one
          OP_per solve with its refinement and certification (docs/guide/cost.md), so
          10^6 landings are years of CPU, every shard reads the whole perturbation table (n
          rows), and the 95 % Clopper-Pearson interval of the injury-prone fraction is then
          narrower than +-0.1 percentage points
        type: integer
        minimum: 1
        maximum: 1000000
        default: 24
      seed:
        description: >-
          root seed; landing i draws its perturbation from SeedSequence(seed, spawn_key=(i,)),
          so its perturbation depends on (seed, i, sd_deg) only, not on n or the shard size
        type: integer
        minimum: 0
        default: 20190101
      sd_deg:
        description: >-
          standard deviations of the Gaussian posture perturbations at t1 (deg; Barone et al.
          1999, each leg drawn separately); 0 switches a component off
        type: object
        default: {}
        additionalProperties: false
        properties:
          trunk: {type: number, minimum: 0, default: 9.2}
          hip: {type: number, minimum: 0, default: 9.4}
          knee: {type: number, minimum: 0, default: 8.7}
          ankle: {type: number, minimum: 0, default: 5.2}
      shard_size:
        description: >-
          landings per shard job; shard k holds the global indices [k*size, min(n, (k+1)*size)).
          Does not change any result, only how the work is split. The study has ceil(n /
          shard_size) shard jobs, at most x-max-shard-jobs (checked with n when the config is
          parsed): Snakemake plans every job of the DAG before any runs, about 3-4 ms and 30 kB per
          shard job (measured: `snakemake -n` with 10000 shards 30-40 s, 0.4 GB), so 10^5 shards
          would take minutes and gigabytes just to plan; SLURM's default MaxJobCount is 10000 too.
        type: integer
        minimum: 1
        default: 8
        x-max-shard-jobs: 10000
      threshold:
        description: injury-prone if the peak ACL force of either knee exceeds this (N)
        type: number
        exclusiveMinimum: 0
        default: 2000.0
      confidence:
        description: confidence level of the Clopper-Pearson interval of the injury-prone fraction
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.95
      allow_failed_reference:
        description: >-
          continue the study when OP_ref does not converge (the reference is stored with its
          status and the summary says so). false (default): the reference rule fails, since
          perturbations around an unconverged reference mean little. true is for quick test runs.
        type: boolean
        default: false
      audit:
        description: >-
          classification-stability audit (skiacl.ocp.multistart, skiacl.study.audit): a seeded sample
          of the landings (u_i from SeedSequence(seed, spawn_key=(i, 1)), the k smallest, k =
          max(min_landings, ceil(fraction n)), at most n) is solved again from independent starts;
          J2, peak ACL and class of each start are recorded in the landing's attempts, and
          summary.json gives how often the class of the study's solution differs from the
          lowest-J2 start's (Clopper-Pearson interval) and how often it is not the lowest J2.
          Costs one solve per start per audited landing
        type: object
        default: {}
        additionalProperties: false
        properties:
          fraction: {type: number, minimum: 0, maximum: 1, default: 0.1,
                     description: "share of the landings audited"}
          min_landings: {type: integer, minimum: 0, default: 5,
                         description: "at least this many landings audited (at most n)"}
          starts:
            description: >-
              the independent starts: "kinematic" (the warm start from OP_per(0)), "reference"
              (OP_ref's trajectory, primal only) and "adaptive" (the warm start from OP_per(0)
              with IPOPT's adaptive barrier); the start that is the study's own path
              (ocp.warm_start_from with the kinematic guess, without continuation or extra
              starts) is skipped, its solution being the landing's own
            type: array
            items: {enum: [kinematic, reference, adaptive]}
            uniqueItems: true
            default: [kinematic, reference, adaptive]
      certify:
        description: >-
          certification of the landings whose class the choice of local optimum can change
          (skiacl.ocp.certify): a converged landing whose deciding peak lies in the band (ratios
          of the threshold), or, with uncertain, whose class could flip within its mesh error, is
          solved again from the starts, and the study reports the solution of lowest J2 (a start
          replaces the study path's only when its J2 is lower by more than 1e-3 relative); every
          start's J2, peak and class stay in the landing's attempts. Two converged solutions of
          equal J2 (within 1e-3, plus both J2 mesh errors with tie_mesh_error) and different
          class make the landing numerically uncertain (a tie).
          Changing the band, the starts or (while enabled) the threshold re-solves the shards
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true, description: "certify the landings in the band"}
          band:
            description: >-
              [lo, hi]: peak / threshold ratios of the landings certified. Measured by
              bench/certify_band.py (bench/results/certify_band.json): the 0.99 regression
              quantile of how far the lowest-J2 start moves the peak, |dP| <= a + b P (58
              landings: 353 N + 0.45 P), gives the peaks that can change class, |P - T| <= a + b P;
              the default is that band rounded outwards to 0.01. A side-specific fit
              (bench/results/certify_band_sides.json: rises of at most 305 N, so lo = 0.85) was
              tried in 0.9.0 and refuted by the comparison with 0.8.0 (bench/results/study_cost.json):
              landing 27 of the seed 20190101, at 1123 N, rose by 1838 N to its lowest-J2 optimum
            type: array
            items: {type: number, minimum: 0}
            minItems: 2
            maxItems: 2
            default: [0.56, 2.15]
          uncertain:
            description: "also certify the landings whose class could flip within their mesh error"
            type: boolean
            default: true
          tie_mesh_error:
            description: >-
              a tie is two converged solutions of different class whose J2 differ by at most
              1e-3 relative plus both solutions' J2 mesh errors (the change of J2 between their
              last two mesh levels; each solution is refined on its own mesh, so J2 closer than
              that do not say which optimum is lower). false: 1e-3 alone, the rule before this
              setting. Measured by bench/optimum_spread.py (bench/results/optimum_spread.json):
              on 97 certified landings the median J2 mesh error (0.17-0.43 %) exceeded 1e-3, and 2
              landings had an optimum of the other class within it that 1e-3 alone did not flag.
              Changes only the certify jobs (their hash), not the shards' solves
            type: boolean
            default: true
          starts:
            description: the starts solved (as study.audit.starts)
            type: array
            items: {enum: [kinematic, reference, adaptive]}
            uniqueItems: true
            minItems: 1
            default: [kinematic, reference, adaptive]
          screen:
            description: >-
              stop refining a start once even the lowest J2 its refinement could still reach
              (J2 of its level times that level's ocp.refinement.envelope j2_ratio) is above the
              branch's J2 by more than a tie allows (skiacl.ocp.certify.j2_screen): it can then
              neither replace the branch nor tie with it. Needs ocp.refinement.envelope
            type: boolean
            default: true
          failed:
            description: >-
              also solve a landing whose own solve failed from the starts before it is excluded
              from the fraction; a start's converged solution is then reported. Those that still
              fail count in the fraction's numerical bounds, once as not injury prone and once as
              injury prone
            type: boolean
            default: true
      risk:
        description: >-
          the risk model over the perturbation (skiacl.study.risk, rule risk_model): the logistic
          fit and the cross-validated check of it by boosted trees. These settings change only
          risk.json and its figure, never a solve
        type: object
        default: {}
        additionalProperties: false
        properties:
          folds:
            description: >-
              stratified cross-validation folds of both AUCs (fewer when a class has fewer
              landings). [estimate]: the common 5-fold split (Hastie, Tibshirani and Friedman
              2009, The Elements of Statistical Learning, sec. 7.10), which at n = 200 and about
              a third injury prone leaves about 13 injury-prone landings in each test fold
            type: integer
            minimum: 2
            default: 5
          newton_maxiter:
            description: >-
              at most this many Newton iterations of the logistic fits (statsmodels Logit, and
              firthmodels' Firth fit and its profile intervals); a convergence limit, not a
              model choice (a well-posed fit converges in under 20)
            type: integer
            minimum: 1
            default: 200
          boosting:
            description: >-
              the flexible check, scikit-learn's HistGradientBoostingClassifier. [estimate]:
              trees of depth 3 can represent interactions of up to three perturbation
              components; learning rate 0.1 (the library's default) with 200 rounds (its default
              100, doubled for the smaller steps a depth limit leaves)
            type: object
            default: {}
            additionalProperties: false
            properties:
              max_depth: {type: integer, minimum: 1, default: 3, description: "depth of each tree"}
              learning_rate: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.1, description: "shrinkage of each tree (1)"}
              max_iter: {type: integer, minimum: 1, default: 200, description: "boosting rounds"}
              min_samples_leaf: {type: integer, minimum: 1, default: 20, description: "fewest landings in a leaf (scikit-learn's default); a training fold of fewer than twice this cannot be split, and the trees' AUC is then not computed"}
  tables:
    description: Table 1 and Table 2 (Markdown and LaTeX formatting; the CSV files keep full numbers).
    type: object
    default: {}
    additionalProperties: false
    properties:
      digits: {type: integer, minimum: 0, maximum: 6, default: 1,
               description: "decimals of the angles in Table 1"}
  figures:
    description: Figure settings; editing them reruns only the figure rules.
    type: object
    default: {}
    additionalProperties: false
    properties:
      dpi: {type: integer, minimum: 50, maximum: 1200, default: 150, description: "PNG resolution"}
      histogram_bins: {type: integer, minimum: 2, default: 30, description: "bins of Figure 2"}
      model_left_offset:
        description: >-
          drawing-only shift (m, slope frame) of the left leg in Figure 1, so that it is not hidden
          behind the right leg in the planar drawing
        type: array
        items: {type: number}
        minItems: 2
        maxItems: 2
        default: [0.0, 0.0]
      animation:
        description: >-
          the landing animations (skiacl.figures.animate: the reference and each group's medoid
          landing; python -m skiacl animate takes the same settings as options)
        type: object
        default: {}
        additionalProperties: false
        properties:
          fps: {type: number, exclusiveMinimum: 0, maximum: 60, default: 15, description: "frames per second of the file"}
          duration_s:
            {type: number, exclusiveMinimum: 0, maximum: 120, default: 6.0,
             description: "playing time (s); frames = round(fps * duration_s), spread evenly over the solution"}
          dpi: {type: integer, minimum: 30, maximum: 300, default: 80, description: "resolution of the frames"}
          format: {enum: [gif, mp4], default: gif, description: "gif (Pillow) or mp4 (needs ffmpeg)"}
          force_scale_m_per_kn:
            {type: number, exclusiveMinimum: 0, default: 0.25,
             description: "arrow length of the snow contact forces (m per kN)"}
  export:
    description: >-
      OpenSim export of the medoid landings (results/<variant>/export/medoids/, skiacl.study.export):
      a .sto with Moco-style path columns (radians) and a .mot in degrees.
    type: object
    default: {}
    additionalProperties: false
    properties:
      mot_preset:
        description: "column names of the .mot (skiacl.data.opensim presets); none: .sto only"
        enum: [gait2392, rajagopal2015, moco, none]
        default: gait2392
  resources:
    description: >-
      Resources of the solve jobs (memory in MB, runtime in minutes), read by cluster executors;
      cluster-specific keys (partition, account) belong in a profile.
    type: object
    default: {}
    additionalProperties: false
    properties:
      reference:
        type: object
        default: {}
        additionalProperties: false
        properties:
          mem_mb: {type: integer, minimum: 100, default: 4000}
          runtime: {type: integer, minimum: 1, default: 60, description: "minutes"}
      shard:
        type: object
        default: {}
        additionalProperties: false
        properties:
          mem_mb: {type: integer, minimum: 100, default: 3000}
          runtime: {type: integer, minimum: 1, default: 10,
                    description: "minutes for building OP_per and writing the shard"}
          runtime_per_landing: {type: number, minimum: 0, default: 20,
                                description: "minutes per landing, added to runtime (the paper: ~15 min per solve)"}
      environment:
        type: object
        additionalProperties: {type: string}
        x-expected: "a mapping of environment variable names to strings"
        default:
          GLIBC_TUNABLES: "glibc.malloc.hugetlb=1:glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=1073741824:glibc.malloc.top_pad=67108864"
        description: >-
          environment variables every job starts with (set by the Snakefile unless the shell that
          runs snakemake already sets them; {} = none). The default keeps MUMPS's workspace in the
          heap on transparent huge pages instead of fresh pages from the kernel at every
          factorization (glibc >= 2.35 tunables; other C libraries ignore them): bitwise the same
          solves, 16 % less CPU on two landings (system time 5x smaller; bench/ipopt_levers.py run
          with and without it, docs/performance.md)
  sweep:
    description: >-
      Sensitivity variants: name -> overrides. Each variant is the base configuration deep-merged
      with its overrides and writes results/<name>/ like the base study (variant "base",
      results/base/). A non-empty sweep adds results/sweep/ (table and figure comparing the
      injury-prone fraction). The merged configuration of every variant is validated against this
      schema, so a misspelt or out-of-range override fails before any solve.
    type: object
    default: {}
    propertyNames:
      pattern: "^[A-Za-z][A-Za-z0-9_-]*$"
      not: {enum: [base, sweep]}
      x-expected: "a variant name matching ^[A-Za-z][A-Za-z0-9_-]*$, other than base and sweep (reserved)"
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        description: {type: string}
        model_overrides:
          description: dotted model-parameter keys, merged over the base model_overrides
          type: object
          propertyNames:
            pattern: "^[A-Za-z0-9_]+(\\.[A-Za-z0-9_]+)*$"
        study:
          description: keys of the study section (partial), merged over the base study
          type: object
        ocp:
          description: keys of the ocp section (partial), merged over the base ocp
          type: object
        recording:
          description: >-
            keys of the recording section (partial), merged over the base recording: a variant on
            another recording (its own OP_ref and OP_per solves; its landing i keeps base's
            perturbation, so the comparison with base stays paired)
          type: object
        noise_floor:
          description: >-
            true for a variant that differs from base only in a solver option that must not change
            the answer (e.g. another MUMPS ordering): its changes against base are the numerical
            noise floor of every paired comparison (rule compare_variants). At most one variant.
          type: boolean
          default: false
