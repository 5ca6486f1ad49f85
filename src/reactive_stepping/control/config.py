"""The controller's one configuration: every parameter, its unit, and where its value comes from.

Values marked *paper* are those of Choi et al.; the others are this project's choices, with the
reason next to them. Override any of them with ``--set group.key=value`` or a TOML file whose
tables mirror the groups (see :mod:`reactive_stepping.config`).

**Settings are relative to the robot** (DESIGN.md §1, :class:`~reactive_stepping.model.sizes.
RobotSizes`), so that one set of defaults serves every robot; the suffix of a name is its unit:

===================== ==================================================================
suffix                the value is a multiple of
===================== ==================================================================
``_leg_lengths``      the leg length (hip joint to sole centre, standing)
``_stance_widths``    the stance width (between the sole centres, standing)
``_sole_lengths``     the sole's length; ``_sole_widths`` its width
``_weights``          the robot's weight m g (forces)
``_g``                gravity's acceleration g
``_omega2``           ω² = g / z₀ (stiffness gains, s⁻², and angular accelerations, rad/s²)
``_omega``            ω = √(g / z₀), the linear inverted pendulum's frequency (damping
                      gains and rates, s⁻¹)
``_time_constants``   the pendulum's time constant 1/ω (durations)
===================== ==================================================================

Servo and filter time constants (``_s``), angles (``_rad``, ``_deg``), weights of the QP's
terms and plain ratios are the same for every robot. Each default was the paper robot's
absolute value (56 kg, z₀ = 0.798 m, ω = 3.505 rad/s, leg 0.724 m, stance 0.18 m, soles 0.22 ×
0.11 m) divided by its unit and rounded to three digits; the docstrings give both. Every PD pair
is close to critically damped (K_d ≈ 2 √K_p).
"""

from __future__ import annotations

from dataclasses import dataclass, field

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class MomentumControllerConfig:
    """Stages 1-3 of the momentum controller (DESIGN.md §3).

    Attributes:
        respected_weight: weight of the respected momentum components in the stage-1 least
            squares, relative to 1 for the sacrificed ones. 1e3 makes the respected part exact to
            ~1e-6 relative while keeping the problem well conditioned.
        force_regularization: weight of ‖ρ‖² in stage 1 (N⁻² relative to the wrench residual);
            spreads the load over the corners so that CoPs stay off the sole edges.
        friction_margin: the friction pyramid uses μ · margin (pyramid inscribed in the cone).
        min_normal_force_weights: each supporting foot's normal force is at least this (stage
            1): 0.0364 m g, 20 N on the paper robot.
        cop_margin_sole_widths: stage 1 places the basis forces at the sole corners moved this
            far inward, so every planned CoP stays at least this far inside the sole's edges:
            0.136 sole widths, 15 mm on the paper robot.
        friction_basis_per_corner: edges of the friction pyramid at each sole corner.
        swing_weight / upper_body_weight / pelvis_weight / posture_weight: stage-2 task weights
            (momentum and support-foot constraints are hard). Swing foot first, then the trunk
            kept upright, then the upper-body pose, then a weak whole-body posture term that only
            removes the null space (legs).
        realize_weights_linear / realize_weights_angular: per row of ḣ (l̇_x, l̇_y, l̇_z, k̇_x,
            k̇_y, k̇_z), the stage-2 weight of realising stage 1's ḣ_a (per N², (N·m)²) when
            the linear (postural) or angular (stepping) momentum is respected. 1e3 is, against
            the motion tasks, the paper's hard constraint. Under postural balance k̇ is soft
            (0.1): the pelvis and upper-body tasks then bring the trunk back upright within about
            a second (with 1, in about three; hard, never: docs/momentum-controller.md). While
            stepping k̇_x and k̇_y are soft
            (1): with every row hard a fast swing leg must be balanced by whipping the upper
            body at several times its torque limits; soft, the contact forces are re-fitted to
            the motion (stage 3 stays consistent) and the trunk takes the swing's reaction. Yaw
            stays hard: a soft yaw asks the support sole for more friction torque than it has.
        torque_weight: weight of the term ‖τ/τ_max‖² (momentum/tasks/torque_regularization.py).
        acceleration_regularization: ‖x‖² weight; keeps the QP strictly convex.
        swing_kp_omega2 / swing_kd_omega: swing-foot PD giving a_sw = Kp (T_d ⊖ T) + Kd (v_d −
            v), Kp in ω², Kd in ω: 203 ω² and 28.5 ω, 2500 s⁻² and 100 s⁻¹ on the paper robot
            (ω_n = 14.3 ω, critically damped).
        swing_rotation_kp_omega2 / swing_rotation_kd_omega: same for the swing-foot orientation.
        swing_max_acceleration_g / swing_max_angular_acceleration_omega2: the PD output is
            clipped to these norms: 10.2 g and 81.4 ω² (100 m/s² and 1000 rad/s² on the paper
            robot; a human swing foot peaks near 30-50 m/s²).
        pelvis_kp_omega2 / pelvis_kd_omega: pelvis orientation PD toward upright; not in the
            paper, whose k_d = 0 damps rotation but does not restore the trunk's attitude after
            a lean. ω² and 2ω (critically damped), ω = √(g / z₀) the robot's inverted-pendulum
            frequency (3.5 rad/s on the paper robot): the trunk is turned back no faster than
            the body can be
            carried by its feet. With 100 and 20 s⁻¹ (stop 12) the task asked for up to
            100 rad/s² after a strong push, which the ground cannot give once the CoP is at the
            sole's edge; the QP met it by whipping the arms (elbows at 24 rad/s) into their
            stops (110 N forward: 2 % of the ticks), and in a wide stance, where the pelvis
            cannot be quite level at the standing CoM height, its standing demand made the upper
            body creep from its pose at 4°/s (100 N backward: not recovered at 6 s).
            (docs/stepping-robustness.md, change 7.)
        upper_body_kp_omega2 / upper_body_kd_omega: θ̈_d^u = Kp (θ_default − θ) − Kd θ̇ (paper:
            "the upper body maintains the default pose"): 8.14 ω², 5.71 ω (100 s⁻², 20 s⁻¹ on
            the paper robot).
        posture_kp_omega2 / posture_kd_omega: gains of the weak whole-body posture term: 2.03
            ω², 2.85 ω (25 s⁻², 10 s⁻¹).
        joint_limit_margin_rad / joint_limit_time_constant_s / joint_limit_response_s: the
            joint position limit of the QP (momentum/limits/joint_position.py): joints stop this
            far short of their stops, approaching them no faster than a first-order decay of this
            time constant, the velocity bound met within the response time.
        upper_body_joint_limit_margin_rad: the margin of the upper-body joints (arms, waist,
            neck), which can be set apart from the legs'. The realised motion overshoots the
            planned approach by up to ~0.03 rad (Talos pushed forward at 0.9 m/s: its shoulder
            decelerates at half the planned rate, then the touchdown's jolt carries it onto
            its stop), so at 0.03 an arm sits on its stop on 1.1-1.3 % of the ticks of two
            strong pushes; 0.06 brings them to 0.3 % and 0 %, but recovers 229 of the seed-10
            campaign's first 300 runs against 235 (the arms' range is used to recover double
            pushes), so the default stays the legs' 0.03 (docs/stepping-robustness.md, stop 23).
            Those figures are from before ``joint_limit_bias_time_constant_s`` (stop 25), with
            which no arm reaches its stop in those runs at 0.03.
        joint_limit_braking_fraction: the share β of a joint's torque limit that the joint
            position limit counts on for braking its own inertia before the stop (0.5).
        joint_limit_bias_time_constant_s: T of the low-passed gap between the joints' realised
            and planned accelerations (control/acceleration_bias.py), which the joint position
            limit plans around, clipped to the joint's braking deceleration; 0: off (the plan
            is taken as realised). 0.02 s: a push or a touchdown carries an arm on past its
            planned braking for tens of milliseconds (Talos's shoulder, the paper robot's
            clavicle at 170 N: on their stops 1.1-1.3 % of the ticks without it, 0 % with it;
            0.17 % and 0.4 % for Talos at 0.01 and 0.04 s; docs/stepping-robustness.md,
            change 16).
        joint_limit_bias_upper_body_only: keep that bias for the upper-body joints only (the
            legs' gap is the soles' contact chatter, which the bounds should not follow).
        ankle_torque_fraction: stage 1 keeps the supporting ankles' torques within this share
            of their limits whenever its first solution asks for more (momentum/admissible.py);
            the rest is left for the foot's own dynamics, which stage 1 does not model.
        solver: the QP solver by name ("daqp" or "proxqp", momentum/solver.py).
        soft_limit_weight: when the joint limits make the QP infeasible, they are kept as soft
            bounds with this weight on their violation (per (rad/s²)²).
    """

    respected_weight: float = 1.0e3
    force_regularization: float = 1.0e-4
    friction_margin: float = 0.8
    cop_margin_sole_widths: float = 0.136
    min_normal_force_weights: float = 0.0364
    friction_basis_per_corner: int = 4
    swing_weight: float = 100.0
    pelvis_weight: float = 3.0
    upper_body_weight: float = 1.0
    posture_weight: float = 0.05
    realize_weights_linear: tuple[float, float, float, float, float, float] = (
        100.0,
        100.0,
        100.0,
        0.1,
        0.1,
        0.1,
    )
    realize_weights_angular: tuple[float, float, float, float, float, float] = (
        100.0,
        100.0,
        100.0,
        1.0,
        1.0,
        100.0,
    )
    torque_weight: float = 10.0
    acceleration_regularization: float = 1.0e-6
    swing_kp_omega2: float = 203.0
    swing_kd_omega: float = 28.5
    swing_rotation_kp_omega2: float = 203.0
    swing_rotation_kd_omega: float = 28.5
    swing_max_acceleration_g: float = 10.2
    swing_max_angular_acceleration_omega2: float = 81.4
    pelvis_kp_omega2: float = 1.0
    pelvis_kd_omega: float = 2.0
    upper_body_kp_omega2: float = 8.14
    upper_body_kd_omega: float = 5.71
    posture_kp_omega2: float = 2.03
    posture_kd_omega: float = 2.85
    joint_limit_margin_rad: float = 0.03
    upper_body_joint_limit_margin_rad: float = 0.03
    joint_limit_time_constant_s: float = 0.05
    joint_limit_response_s: float = 0.02
    joint_limit_braking_fraction: float = 0.5
    joint_limit_bias_time_constant_s: float = 0.02
    joint_limit_bias_upper_body_only: bool = True
    ankle_torque_fraction: float = 0.9
    solver: str = "daqp"
    soft_limit_weight: float = 1.0e4


@dataclass(frozen=True)
class PosturalConfig:
    """Postural balance, paper eq. 1-2.

    l̇_d = Γ_lp m (r_Gd − r_G) + Γ_ld (l_d − l),   k̇_d = Γ_kd (k_d − k).

    clamp_to_support_polygon: limit the horizontal l̇_d so that its CoP (with k̇ = 0) stays in the
    support polygon of the inset sole corners. Beyond that, respecting the linear momentum can
    only be paid for in forward pitch, which grows without bound (after a step the body still
    moves at ~1 m/s and the damping alone asks for ~500 N of braking), and the desired-CoP
    indicators, which weigh the angular momentum by d_k, then send the next step far away. On
    the stepping case set (scripts/stepping_cases.py) it turns 6/8 recovered pushes into 7/8,
    most with a single step.

    Gains are diagonal (x, y, z), in ω² (Γ_lp) and ω (Γ_ld, Γ_kd). Γ_lp = 3.26 ω² and Γ_ld =
    3.59 ω make the CoM a critically damped second-order system (ω_n = 1.8 ω; 40 s⁻² and 12.6
    s⁻¹ on the paper robot); Γ_kd = 2.85 ω (10 s⁻¹) damps angular momentum.

    settle_reach_leg_lengths: an airborne foot (after a step that did not end in a touchdown)
    is put down where it is if within this distance of the support foot, else moved toward its
    standing place beside it until within it: 0.622 leg lengths (0.45 m).

    lower_to_reach / leg_reach_fraction / max_lowering_leg_lengths: the CoM height held is
    lowered until both supporting legs reach their soles (this fraction of the straight leg,
    hip to sole: 0.99 is a knee bent by about 16° with equal thigh and shank, L cos(θ/2)) with
    the pelvis upright, by at most this many leg lengths
    (:func:`.behaviors.postural.reachable_com_height_m`). After a long step the robot stands in
    a lunge, where the standing height can only be held with the pelvis pitched: the G1 after
    a 0.44 m forward step stood with its pelvis at 4.3° and its trunk at 5.3°, not upright.
    0.05 leg lengths is about the 5 % of z₀ that DESIGN §1's "recovered" allows.
    """

    com_stiffness_omega2: Vec3 = (3.26, 3.26, 3.26)
    com_damping_omega: Vec3 = (3.59, 3.59, 3.59)
    angular_damping_omega: Vec3 = (2.85, 2.85, 2.85)
    clamp_to_support_polygon: bool = True
    settle_reach_leg_lengths: float = 0.622
    lower_to_reach: bool = True
    leg_reach_fraction: float = 0.99
    max_lowering_leg_lengths: float = 0.05


@dataclass(frozen=True)
class IndicatorGains:
    """Gains (d_l, d_k) of a desired-CoP indicator (paper eq. 9-10), in multiples of ω: d_l = ω
    with d_k = 0 is the instantaneous capture point (:mod:`.geometry.desired_cop`)."""

    linear_omega: float
    angular_omega: float


@dataclass(frozen=True)
class IndicatorsConfig:
    """The three desired-CoP indicators (paper Sec. IV-A; values: paper, over ω).

    trigger / lift / target: (d_l, d_k) in ω: (1.14, 1.14), (0.571, 0.571) and (1.14, 7.13),
        the paper's (4, 4), (2, 2) and (4, 25) s⁻¹ on its robot.

    external_wrench: add the estimated disturbance still acting to each indicator (the CoP
        that holds it, :mod:`.external_wrench`; not in the paper): a long push then triggers,
        lifts and aims its steps as holding it needs. On by default since the landing target
        presses into the ground (stop 16): on the first 300 runs of the seed-10 campaign it
        recovers 231 against 215 without (normalised Δv 0.4-0.6: 47/51 against 45/51;
        docs/stepping-robustness.md, change 10). False gives the paper's indicators.
    external_wrench_time_constant_s: the observer's time constant T (its estimate is the
        disturbance low-passed with T).
    external_wrench_onset_fraction: a push counts from when its estimated horizontal force
        exceeds this fraction of the weight; the indicators hold the part of it the pendulum
        will still feel if it lasts as long again (``ExternalWrenchObserver.expected``).
    """

    trigger: IndicatorGains = field(default_factory=lambda: IndicatorGains(1.14, 1.14))
    lift: IndicatorGains = field(default_factory=lambda: IndicatorGains(0.571, 0.571))
    target: IndicatorGains = field(default_factory=lambda: IndicatorGains(1.14, 7.13))
    external_wrench: bool = True
    external_wrench_time_constant_s: float = 0.03
    external_wrench_onset_fraction: float = 0.05


@dataclass(frozen=True)
class SteppingConfig:
    """Reactive stepping (paper Sec. III).

    Attributes:
        alpha_stance_widths: CoM shift toward the support foot in the preparatory phase (α of
            eq. 4), in stance widths. The paper leaves it to experiment; 0.222 (0.04 m on the
            paper robot) moves the CoM ~45 % of the way to the support foot's centre before the
            lift.
        lift_polygon_scale: the lift indicator is tested against the support polygon scaled by
            this factor about its centroid (paper: 70 %).
        lift_length_factor / land_length_factor: L = factor × |CoM − support foot| (paper: 0.8 and
            1.0).
        landing_switch_distance_sole_lengths: lifting → landing when the swing foot is this
            close to s_proj (paper: 2 cm; 0.0909 sole lengths).
        collision_avoidance: foot-collision avoidance on (paper Sec. III-D).
        collision_half_base_leg_lengths: L_0, half of the triangle's base (not given in the
            paper): 0.829 leg lengths (0.6 m).
        collision_height_leg_lengths: L_d, the triangle's height (not given in the paper). L_0 =
            L_d gives a 45° half-angle: a target beyond the support foot is moved in front of
            its toe (or behind its heel), far enough for the foot to pass the support foot.
        crossover_min_angle_deg: with "no_crossover", a step counts as a cross-over only when
            its target's direction from the support foot is at least this far off the pelvis
            heading. 0 (default): any target more than the margin across. 20° was used to let
            the rear foot of a front-to-back stance pass beside the front one to a target a few
            cm across; it also let the right foot cross in front of the left one for a 120 N
            push at 45° (17° at the trigger), which fell. Since ``skip_useless_steps`` no step
            is forced when neither foot can usefully step, and 0 recovers more of the case set
            and of a random campaign (docs/stepping-robustness.md).
        crossover_margin_sole_widths: with "no_crossover", a step counts as a cross-over only when
            its target lies more than this far across the line through the support foot along the
            pelvis heading: half a sole width (0.055 m on the paper robot). A forward step that
            drifts a little inward is not a cross-over; a box from behind-right, whose target lies
            0.1 m beyond the left foot, is (with a full sole width the right foot crossed over in
            front of the left one and the robot fell).
        swing_foot_rule: "farther" (paper: the foot farther from the target stepping point,
            which makes lateral steps cross-over steps), "nearer", or "no_crossover" (default):
            the farther foot unless its step would cross over the other foot, then a side step
            with the nearer one. Cross-over steps of this robot catch the support leg even with
            the collision triangle (its 0.22 m soles must pass a 0.22 m sole); the paper's rule
            stays available, e.g. for the Fig. 10 comparison.
        max_step_length_leg_lengths: s_des is kept within this distance of the support sole's
            centre (the legs' reach; DESIGN §5's l_max): 0.829 leg lengths, 0.6 m on the paper
            robot. The desired CoP of a strong push can lie a metre
            ahead, where the swing foot hovers at full extension while the body falls; a
            reachable step lands sooner and another step follows if needed. Large = paper.
        skip_useless_steps: with "no_crossover", no step starts while the farther foot's step
            would cross over and the nearer foot's would not be useful (ReactiveStep.swing_choice:
            it would not land nearer the target stepping point than that foot's sole reaches
            now): the robot brakes on its feet under postural balance until a useful step
            exists.
        rechoose_swing_in_preparatory: re-apply the swing-foot rule every preparatory tick
            (both feet are still down) instead of only at the trigger: the target stepping
            point keeps moving while the weight shifts, and a choice made at the trigger can
            turn into a cross-over step by lift-off.
        min_step_width_stance_widths: with the "no_crossover" rule, s_des is kept at least this far
            (in stance widths) to the swing foot's side of the support foot (across the support
            foot's heading), so that a target drifting across during the swing does not turn the
            step into a cross-over. Off (0) by default: 0.10 m (about a sole width) saves seed 3 of
            the box set, where a box from behind draws the left foot in front of the right one and
            the robot stands cross-legged until the next box fells it; but any width from 0.03 m on
            makes an 80 N sideways push fall, whose later steps bring the trailing foot in under the
            body (docs/stepping.md).
        closing_steps: with "no_crossover", when the farther foot's step would cross over and
            the nearer foot's side step would leave the farther foot to carry the body beyond
            its reach (the linear inverted pendulum's capture point, after a step's time on it,
            lies more than the maximum step length from it: :func:`behaviors.stepping.reach_miss_m`)
            while it would stay nearer in reach on the nearer foot, the farther foot makes a
            closing step instead: it lands on its own side of the nearer foot, at least the
            standing stance width from it. A side step that lifts the only loaded foot while
            the other stands unloaded far behind drops the body onto that foot. Only a foot
            standing more than half a sole width wider than the stance width closes in.
        closing_before_widest_stance: with ``closing_steps``, the farther foot also closes in
            when the nearer foot's side step would land farther from it, across the nearer
            foot's heading, than the robot's widest stance (``RobotSizes.widest_stance_m``: the
            widest the legs stand in with the CoM over one sole, every joint in its range; 0.39 m
            on the paper robot, 0.29 m on the G1, 0.42 m on Talos): from a wider stance no foot
            lifts for the next step without a hip or ankle roll on its stop (Talos pushed
            sideways: two side steps of 0.18 and 0.20 m left the feet 0.60 m apart and it fell;
            docs/stepping-robustness.md, change 15).
        step_time_constants: the time a side step takes, trigger to touchdown, in units of
            the pendulum's time constant 1/ω: 0.6, 0.17 s on the paper robot (measured: its side
            steps swing for 0.12-0.14 s after a preparatory shift of 0.02-0.05 s).
        landing_clearance_sole_widths: with avoidance on, s_des is also kept this far from the
            support sole (same-size soles), so that the foot does not land on or against it:
            0.364 sole widths (0.04 m).
        collision_apex_at_liftoff: the triangle's apex is the swing foot's ground point at
            lift-off, fixed for the step; otherwise it follows the swing foot (the triangle then
            turns as the foot swings and stops covering the support foot).
        com_stiffness_omega2 / angular_damping_omega: Γ_lp (in ω²) and Γ_kd (in ω) while
            stepping (l_d = l makes Γ_ld moot). Γ_lp = 0.814 ω² (10 s⁻²) horizontally: r*_Gd
            follows the swing foot, and the postural 3.26 ω² (40 s⁻²) would then pull the CoM
            forward with ~200 N as the foot swings out.
        preparatory_com_stiffness_omega2: Γ_lp in the preparatory phase, which must actually
            move the CoM by α toward the support foot before the lift (the lifting value is too
            soft).
        hold_standing_height: r_Gd's height is the standing CoM height instead of the paper's
            current CoM height (which leaves the height free to drift after a touchdown bounce,
            and a tall body cannot reach the ground on a long step).
        lower_to_reach / leg_reach_fraction / max_lowering_leg_lengths: while a step target lies
            beyond the reach of the swing leg (``leg_reach_fraction`` of its straight length,
            hip to sole) at the current hip height, r_Gd is lowered until it is in reach, by at
            most this many leg lengths. Holding the standing height, a long step ends with the
            swing knee straight and the foot hovering short of the ground while the body falls.
        vertical_damping_omega: Γ_ld,z while stepping (in ω: 3.59 ω, 12.6 s⁻¹), i.e. l_d = l only
            horizontally and l_d,z = 0. The paper accepts all of l; accepting the vertical part lets
            a touchdown bounce lift the body until the support knee locks straight.
        swing_velocity_feedforward: v_d = ṡ_proj (low-passed) instead of the paper's v_d = 0.
            s_proj moves with the CoM at 1-2 m/s during a strong push; with v_d = 0 the swing
            PD lags it by K_d/K_p · ṡ_proj (tens of cm), never comes within the 2 cm switch
            distance, and the robot falls before landing. Feeding the target's own velocity
            forward is not a trajectory: nothing is planned, the target is still recomputed from
            the momentum every tick.
        swing_velocity_filter_s: time constant of the low-pass on ṡ_proj.
        max_swing_height_leg_lengths: s_proj is kept at most this high above the ground. With
            the paper's ray rule the lift target sits 0.2-0.3 m high when s_des is far (a strong
            push), and the hip flexes to ~85° chasing it while the body falls. 0.111 leg
            lengths (0.08 m on the paper robot): a human-like
            clearance that keeps the swing short; with 0.10 m a fast forward swing overshot to
            0.17 m and landed late. Not a knife's edge since the landing presses into the
            ground (stop 16): 170 N forward is recovered with 0.064, 0.07, 0.09 and 0.096 m
            (before, with 0.08 m only; docs/stepping.md).
            Set it large to recover the paper's rule exactly.
        landing_reaches_ground: in landing, when the point at L = 1.0 × |r_G − p_support| along
            the ray is still above the ground, follow the ray down to s_des. The paper's rule
            alone leaves the foot hovering until the CoM has travelled about half-way to s_des,
            which a receding s_des (the body still accelerating) may never allow.
        landing_descent_slope: in landing, the swing target is kept at least this × the horizontal
            distance still to go above the ground (capped by the maximum swing height), so that the
            foot comes down near s_des rather than on a straight line from its lift height, which
            touches down short. 0 turns it off.
        switch_on_height: also go from lifting to landing once the swing foot has risen to within
            the switch distance of s_proj's height. s_proj runs ahead with the body during a
            strong push; the foot then trails it by several cm in the horizontal and may never
            come within 2 cm of it, so the paper's test alone can keep the foot up until a fall.
        liftoff_clearance_leg_lengths: the swing foot has left the ground once unloaded and its
            lowest sole corner is this high (0.0138 leg lengths, 1 cm); only then can lifting
            end or a touchdown count.
        landing_press_leg_lengths: in landing the swing target may lie this far below the
            ground (not deeper), so that the sole presses on the ground and loads (0.0276 leg
            lengths, 2 cm).
        step_from_single_support: with one of two feet in the air (unloaded, and higher than the
            contact's ground height), the trigger indicator is tested against the other foot's
            sole, and a reactive step of the airborne foot starts from its lifting phase. Without
            it a trailing foot that popped up blocked every step (issue 14: the G1 balanced on
            one foot until it fell); postural balance only put it down where it was. On by default:
            on the first 300 runs of the seed-10 campaign 235 recovered against 230 without
            (60 falls against 63), and the G1's 0.9 m/s backward push is recovered (it fell).
        touchdown_max_tilt_deg / touchdown_height_leg_lengths: touchdown needs the swing foot
            loaded
            (force sensing), its sole tilted less than this from level and its lowest corner
            this close to the ground (a swing foot pressed against the other leg also reads a
            load).
    """

    alpha_stance_widths: float = 0.222
    lift_polygon_scale: float = 0.7
    lift_length_factor: float = 0.8
    land_length_factor: float = 1.0
    landing_switch_distance_sole_lengths: float = 0.0909
    collision_avoidance: bool = True
    collision_half_base_leg_lengths: float = 0.829
    collision_height_leg_lengths: float = 0.829
    collision_apex_at_liftoff: bool = True
    landing_clearance_sole_widths: float = 0.364
    rechoose_swing_in_preparatory: bool = False
    min_step_width_stance_widths: float = 0.0
    closing_steps: bool = True
    closing_before_widest_stance: bool = True
    step_time_constants: float = 0.6
    max_step_length_leg_lengths: float = 0.829
    swing_foot_rule: str = "no_crossover"
    crossover_min_angle_deg: float = 0.0
    crossover_margin_sole_widths: float = 0.5
    skip_useless_steps: bool = True
    com_stiffness_omega2: Vec3 = (0.814, 0.814, 3.26)
    angular_damping_omega: Vec3 = (2.85, 2.85, 2.85)
    preparatory_com_stiffness_omega2: Vec3 = (3.26, 3.26, 3.26)
    hold_standing_height: bool = True
    lower_to_reach: bool = True
    leg_reach_fraction: float = 0.95
    max_lowering_leg_lengths: float = 0.15
    vertical_damping_omega: float = 3.59
    swing_velocity_feedforward: bool = True
    swing_velocity_filter_s: float = 0.02
    max_swing_height_leg_lengths: float = 0.111
    landing_reaches_ground: bool = True
    switch_on_height: bool = True
    landing_descent_slope: float = 0.0
    touchdown_max_tilt_deg: float = 10.0
    liftoff_clearance_leg_lengths: float = 0.0138
    touchdown_height_leg_lengths: float = 0.0138
    landing_press_leg_lengths: float = 0.0276
    step_from_single_support: bool = True


@dataclass(frozen=True)
class ContactConfig:
    """Per-foot contact from force sensing, with hysteresis.

    Attributes:
        touchdown_force_weights: a foot is in contact once its normal force exceeds this
            (0.0546 m g, 30 N on the paper robot).
        liftoff_force_weights: and out of contact once it falls below this (0.0182 m g, 10 N).
        ground_height_leg_lengths: a sole whose lowest corner is this close to the ground
            counts as on the ground even when unloaded (it still bounds the support polygon):
            0.00691 leg lengths, 5 mm.
    """

    touchdown_force_weights: float = 0.0546
    liftoff_force_weights: float = 0.0182
    ground_height_leg_lengths: float = 0.00691


@dataclass(frozen=True)
class ControllerConfig:
    """All controller parameters, grouped as the controller's parts."""

    momentum: MomentumControllerConfig = field(default_factory=MomentumControllerConfig)
    postural: PosturalConfig = field(default_factory=PosturalConfig)
    indicators: IndicatorsConfig = field(default_factory=IndicatorsConfig)
    stepping: SteppingConfig = field(default_factory=SteppingConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)


# ------------------------------------------------------------------------------ validation
#: Range checks of :func:`validate_config` (dotted key -> (low, high, low excluded)); every other
#: number must be finite, >= 0 and at most MAX_FACTOR_OVER_DEFAULT times its (positive) default.
_RANGES: dict[str, tuple[float, float, bool]] = {
    "momentum.respected_weight": (0.0, float("inf"), True),
    "momentum.friction_margin": (0.0, 1.0, True),
    "momentum.friction_basis_per_corner": (3.0, 16.0, False),
    "momentum.joint_limit_time_constant_s": (0.0, float("inf"), True),
    "momentum.joint_limit_response_s": (0.0, float("inf"), True),
    "momentum.joint_limit_braking_fraction": (0.0, 1.0, True),
    "momentum.joint_limit_bias_time_constant_s": (0.0, 10.0, False),
    "stepping.lift_polygon_scale": (0.0, 1.0, True),
    "stepping.lift_length_factor": (0.0, float("inf"), True),
    "stepping.land_length_factor": (0.0, float("inf"), True),
    "stepping.max_step_length_leg_lengths": (0.0, float("inf"), True),
    "stepping.leg_reach_fraction": (0.0, 1.0, True),
    "postural.leg_reach_fraction": (0.0, 1.0, True),
    "stepping.crossover_min_angle_deg": (0.0, 180.0, False),
    "stepping.touchdown_max_tilt_deg": (0.0, 90.0, True),
    "indicators.external_wrench_time_constant_s": (0.001, 10.0, False),
    "indicators.external_wrench_onset_fraction": (0.0, 1.0, False),
}
MAX_FACTOR_OVER_DEFAULT = 1000.0


def validate_config(config: ControllerConfig) -> ControllerConfig:
    """``config`` if every value is in its range (gains, weights, lengths, times and forces are
    >= 0 and at most 1000 × their default; the few with tighter ranges in ``_RANGES``).

    Raises:
        InvalidInputError: naming the key, its value and what is allowed.
    """
    import dataclasses
    import math

    from ..errors import InvalidInputError

    def walk(node: object, default: object, prefix: str) -> None:
        for f in dataclasses.fields(node):  # type: ignore[arg-type]
            value, base = getattr(node, f.name), getattr(default, f.name)
            key = prefix + f.name
            if dataclasses.is_dataclass(value):
                walk(value, base, key + ".")
                continue
            values = value if isinstance(value, tuple) else (value,)
            bases = base if isinstance(base, tuple) else (base,)
            for v, b in zip(values, bases, strict=True):
                if isinstance(v, bool) or not isinstance(v, int | float):
                    continue
                low, high, open_low = _RANGES.get(key, (0.0, math.inf, False))
                if isinstance(b, int | float) and b > 0 and key not in _RANGES:
                    high = MAX_FACTOR_OVER_DEFAULT * b
                bad = not math.isfinite(v) or v > high or (v <= low if open_low else v < low)
                if bad:
                    low_text = f"> {low:g}" if open_low else f">= {low:g}"
                    high_text = "" if math.isinf(high) else f" and <= {high:g}"
                    raise InvalidInputError(f"{key} must be {low_text}{high_text}, got {v!r}")

    walk(config, ControllerConfig(), "")
    return config
