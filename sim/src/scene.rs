//! The physical scene: table, block, gantry arm with wrist force sensor and gripper, pan/tilt eye.
//!
//! The gantry is one carriage on a joint with three motorised linear axes (X, Y, Z; rotation locked)
//! from a fixed base; the hand hangs from the carriage on a stiff vertical servo joint whose motor
//! impulse is the wrist force sensor (the impulse of a fixed joint read the same but with a larger
//! speed-dependent error); two 0.2 kg fingers slide on prismatic joints of the hand along X, each
//! driven by a spring motor that stays below its force limit (so the two springs centre the block
//! instead of shoving it). The carriage carries no collider and is counterbalanced (no gravity): it
//! only gives the axes mass to move. Every actuator is a joint motor with a force limit; nothing is
//! teleported.
//!
//! Stepping is driven by the caller: [`Scene::command`] hands a command to a controller,
//! [`Scene::step`] advances 1/240 s and returns the completions of that step.

use rapier3d::prelude::*;

use crate::SimError;
use crate::config::{
    BLOCK_HALF, BlockParams, DESTINATION, DT, EYE_HALF_FOV, EYE_MOUNT, GRAVITY, HOME, SceneConfig, Vec3,
};
use crate::controllers::{
    ArmController, Command, CommandId, Completion, ControllerKind, EyeController, FINGER_OPEN_GAP,
    FingerController, Outcome, check_finite, gaze_direction,
};
use crate::noise::Noise;
use crate::perception::{FINGER_ENTER, Facts, Perception, Readings};

/// Finger pad half extents (X = grip axis thickness, Y width, Z height).
const FINGER_HALF: [f64; 3] = [0.005, 0.015, 0.025];
/// Height of the finger centres above the grasp point: fingertips 1.5 cm below it.
const FINGER_CENTRE_ABOVE_GRASP: f64 = FINGER_HALF[2] - 0.015;
/// Palm half extents; the palm sits on top of the fingers.
const PALM_HALF: [f64; 3] = [0.055, 0.02, 0.01];
const PALM_CENTRE_ABOVE_GRASP: f64 = FINGER_CENTRE_ABOVE_GRASP + FINGER_HALF[2] + PALM_HALF[2];
/// Mass of the carriage that carries the hand (kg).
const CARRIAGE_MASS: f64 = 0.4;
/// The gantry joint's axes, in X, Y, Z order, and their travel (m).
const GANTRY_AXES: [JointAxis; 3] = [JointAxis::LinX, JointAxis::LinY, JointAxis::LinZ];
const GANTRY_LIMITS: [[f64; 2]; 3] = [[-0.45, 0.55], [-0.45, 0.45], [0.0, 0.45]];
const HAND_MASS: f64 = 0.3;
const FINGER_MASS: f64 = 0.2;
const FINGER_FRICTION: f64 = 1.0;
const TABLE_FRICTION: f64 = 0.5;
/// Natural frequency (Hz) of the gantry axes' position servo.
const ARM_SERVO_HZ: f64 = 8.0;
const ARM_MAX_FORCE: f64 = 80.0;
/// Spring constant of each finger's closing motor (N/m): about 12 N of squeeze on the block.
const FINGER_STIFFNESS: f64 = 700.0;
const FINGER_MAX_FORCE: f64 = 40.0;
const SOLVER_ITERATIONS: usize = 6;
/// Wrist force sensor spring (N/m) and damping (N·s/m): 0.5 mm of deflection under the hand's weight.
const WRIST_STIFFNESS: f64 = 20000.0;
const WRIST_DAMPING: f64 = 150.0;
/// Simulated settling before time zero (s): two time constants of the arm's integral term.
const SETTLE_TIME: f64 = 0.5;
/// How long [`Scene::disturb_drop`] forces the fingers open (s).
const SLIP_DURATION: f64 = 0.25;

fn vector(v: Vec3) -> Vector {
    Vector::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

fn array(v: Vector) -> Vec3 {
    [v.x as f64, v.y as f64, v.z as f64]
}

/// The conveyor: the table's surface under the block moves at the belt velocity (a contact tangent
/// velocity), so friction carries the block along at the belt's speed.
struct Conveyor {
    table: ColliderHandle,
    block: ColliderHandle,
    velocity: Vector,
    running: bool,
}

impl PhysicsHooks for Conveyor {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        if !self.running {
            return;
        }
        let sign = if (context.collider1, context.collider2) == (self.table, self.block) {
            1.0
        } else if (context.collider1, context.collider2) == (self.block, self.table) {
            -1.0
        } else {
            return;
        };
        if let Some(manifold) = context.rigid_mut() {
            for contact in manifold.solver_contacts.iter_mut() {
                contact.tangent_velocity = self.velocity * sign;
            }
        }
    }
}

struct Handles {
    gantry: ImpulseJointHandle,
    hand: RigidBodyHandle,
    wrist: ImpulseJointHandle,
    fingers: [RigidBodyHandle; 2],
    finger_joints: [ImpulseJointHandle; 2],
    finger_colliders: [ColliderHandle; 2],
    block: RigidBodyHandle,
    block_collider: ColliderHandle,
}

/// The true state of the block (for judging and tests; controllers and perception never see it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockState {
    /// Centre position.
    pub position: Vec3,
    /// Linear velocity.
    pub velocity: Vec3,
    /// Angular velocity.
    pub angular_velocity: Vec3,
}

/// The whole simulation: physics, sensors, perception and the three controllers.
pub struct Scene {
    config: SceneConfig,
    block: BlockParams,
    world: PhysicsWorld,
    h: Handles,
    steps: u64,
    arm: ArmController,
    finger: FingerController,
    eye: EyeController,
    perception: Perception,
    readings: Readings,
    noise: Noise,
    conveyor: Conveyor,
    slip_steps_left: u32,
    previous_hand_vz: f64,
    max_lift: f64,
    next_id: u64,
    pending: Vec<(ControllerKind, CommandId, Outcome)>,
}

impl Scene {
    /// Builds the scene at rest: hand at [`HOME`], fingers open, eye looking at the table centre.
    pub fn new(config: SceneConfig) -> Result<Scene, SimError> {
        config.validate()?;
        let block = config.block_params();
        let mut world =
            PhysicsWorld { gravity: Vector::new(0.0, 0.0, -GRAVITY as f32), ..PhysicsWorld::default() };
        let params = &mut world.integration_parameters;
        params.dt = DT as f32;
        params.num_solver_iterations = SOLVER_ITERATIONS;
        // Softer-than-default contacts let the heavy fingers squeeze without the block popping out.
        params.contact_softness.natural_frequency = 120.0;
        params.warmstart_joints = true;
        // Nothing here moves fast enough to tunnel (the arm tops out at 0.3 m/s, 1.25 mm a step,
        // against 4 cm bodies): continuous collision detection would only cost time.
        params.max_ccd_substeps = 0;

        // Table: a fixed slab whose top face is z = 0.
        let (_, table_collider) = world.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.02)),
            ColliderBuilder::cuboid(0.6, 0.6, 0.02)
                .friction(TABLE_FRICTION as f32)
                .active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS),
        );
        let (block_body, block_collider) = world.insert(
            RigidBodyBuilder::dynamic().translation(vector(block.start)).can_sleep(false),
            ColliderBuilder::cuboid(BLOCK_HALF as f32, BLOCK_HALF as f32, BLOCK_HALF as f32)
                .mass(block.mass as f32)
                .friction(block.friction as f32),
        );

        // Gantry: the hand's carriage rides on one joint with three motorised linear axes (rotation
        // locked) from a fixed base at the world origin, so the joint coordinates are the grasp
        // point's coordinates. Each axis is a position servo tuned for the mass it moves. (Three
        // stacked carriages on prismatic joints behave alike but cost 28 % more per run.)
        let base = world.insert_body(RigidBodyBuilder::fixed());
        let carriage = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(vector(HOME))
                .gravity_scale(0.0)
                .can_sleep(false)
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    CARRIAGE_MASS as f32,
                    Vector::splat((CARRIAGE_MASS * 0.01) as f32),
                )),
        );
        let moved_mass = CARRIAGE_MASS + HAND_MASS + 2.0 * FINGER_MASS + block.mass;
        let omega = std::f64::consts::TAU * ARM_SERVO_HZ;
        let mut gantry = GenericJointBuilder::new(JointAxesMask::ANG_AXES);
        for (i, axis) in GANTRY_AXES.into_iter().enumerate() {
            gantry = gantry
                .limits(axis, [GANTRY_LIMITS[i][0] as f32, GANTRY_LIMITS[i][1] as f32])
                .motor_model(axis, MotorModel::ForceBased)
                .motor_position(
                    axis,
                    HOME[i] as f32,
                    (moved_mass * omega * omega) as f32,
                    (2.0 * moved_mass * omega) as f32,
                )
                .motor_max_force(axis, ARM_MAX_FORCE as f32);
        }
        let gantry = world.insert_impulse_joint(base, carriage, gantry);

        let (hand, _palm) = world.insert(
            RigidBodyBuilder::dynamic().translation(vector(HOME)).can_sleep(false),
            ColliderBuilder::cuboid(PALM_HALF[0] as f32, PALM_HALF[1] as f32, PALM_HALF[2] as f32)
                .translation(Vector::new(0.0, 0.0, PALM_CENTRE_ABOVE_GRASP as f32))
                .mass(HAND_MASS as f32)
                .friction(FINGER_FRICTION as f32),
        );
        // The wrist: a stiff, damped servo spring along Z whose motor impulse is the force sensor. Its
        // hard stops of ±5 mm stand for the sensor's overload protection.
        let wrist_joint = PrismaticJointBuilder::new(Vector::Z)
            .contacts_enabled(false)
            .limits([-0.005, 0.005])
            .motor_model(MotorModel::ForceBased)
            .motor_position(0.0, WRIST_STIFFNESS as f32, WRIST_DAMPING as f32)
            .motor_max_force(1000.0);
        let wrist = world.insert_impulse_joint(carriage, hand, wrist_joint);

        let finger_q = FINGER_OPEN_GAP / 2.0 + FINGER_HALF[0];
        let mut fingers = Vec::new();
        for side in [-1.0, 1.0] {
            let at = [HOME[0] + side * finger_q, HOME[1], HOME[2] + FINGER_CENTRE_ABOVE_GRASP];
            let (body, collider) = world.insert(
                RigidBodyBuilder::dynamic().translation(vector(at)).can_sleep(false),
                ColliderBuilder::cuboid(FINGER_HALF[0] as f32, FINGER_HALF[1] as f32, FINGER_HALF[2] as f32)
                    .mass(FINGER_MASS as f32)
                    .friction(FINGER_FRICTION as f32),
            );
            let travel = [FINGER_HALF[0] + 0.001, FINGER_OPEN_GAP / 2.0 + FINGER_HALF[0] + 0.005];
            let limits = if side < 0.0 { [-travel[1], -travel[0]] } else { travel };
            let joint = PrismaticJointBuilder::new(Vector::X)
                .local_anchor1(Vector::new(0.0, 0.0, FINGER_CENTRE_ABOVE_GRASP as f32))
                .contacts_enabled(false)
                .limits([limits[0] as f32, limits[1] as f32])
                .motor_model(MotorModel::ForceBased)
                .motor_position(
                    (side * finger_q) as f32,
                    FINGER_STIFFNESS as f32,
                    (2.0 * (FINGER_STIFFNESS * FINGER_MASS).sqrt()) as f32,
                )
                .motor_max_force(FINGER_MAX_FORCE as f32);
            let handle = world.insert_impulse_joint(hand, body, joint);
            fingers.push((body, collider, handle));
        }
        let h = Handles {
            gantry,
            hand,
            wrist,
            fingers: [fingers[0].0, fingers[1].0],
            finger_colliders: [fingers[0].1, fingers[1].1],
            finger_joints: [fingers[0].2, fingers[1].2],
            block: block_body,
            block_collider,
        };
        let table_centre =
            [(block.start[0] + DESTINATION[0]) / 2.0, (block.start[1] + DESTINATION[1]) / 2.0, 0.0];
        let mut scene = Scene {
            noise: Noise::new(config.seed, config.noise),
            conveyor: Conveyor {
                table: table_collider,
                block: block_collider,
                velocity: config
                    .block_velocity
                    .map_or(Vector::ZERO, |v| Vector::new(v[0] as f32, v[1] as f32, 0.0)),
                running: false,
            },
            config,
            block,
            world,
            h,
            steps: 0,
            arm: ArmController::new(HOME),
            finger: FingerController::new(),
            eye: EyeController::new(table_centre),
            perception: Perception::new(DESTINATION),
            readings: Readings {
                time: 0.0,
                hand_position: HOME,
                hand_velocity: [0.0; 3],
                wrist_load: 0.0,
                finger_forces: [0.0; 2],
                finger_gap: FINGER_OPEN_GAP,
                finger_gap_rate: 0.0,
                gaze: [0.0; 2],
                object_position: None,
                object_velocity: None,
            },
            slip_steps_left: 0,
            previous_hand_vz: 0.0,
            max_lift: 0.0,
            next_id: 0,
            pending: Vec::new(),
        };
        // Settle before time zero: the block sinks into its contact, the servos take up the hand's
        // weight and the arm's integrators remove their sag. Then the clock and the facts start afresh.
        for _ in 0..(SETTLE_TIME / DT) as usize {
            scene.step();
        }
        scene.steps = 0;
        scene.max_lift = 0.0;
        scene.conveyor.running = scene.config.block_velocity.is_some();
        scene.pending.clear();
        scene.perception = Perception::new(DESTINATION);
        scene.readings = scene.sense();
        scene.perception.update(&scene.readings);
        Ok(scene)
    }

    /// The configuration the scene was built from.
    pub fn config(&self) -> &SceneConfig {
        &self.config
    }

    /// The block this scene's seed drew.
    pub fn block_params(&self) -> BlockParams {
        self.block
    }

    /// Centre of the destination zone on the table top.
    pub fn destination(&self) -> Vec3 {
        DESTINATION
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.steps as f64 * DT
    }

    /// The latest sensor readings.
    pub fn readings(&self) -> &Readings {
        &self.readings
    }

    /// The latest Table 1 facts.
    pub fn facts(&self) -> Facts {
        self.perception.facts()
    }

    /// Ground truth of the block (not a sensor: for judging and tests).
    pub fn block_state(&self) -> BlockState {
        let body = &self.world.bodies[self.h.block];
        BlockState {
            position: array(body.translation()),
            velocity: array(body.linvel()),
            angular_velocity: array(body.angvel()),
        }
    }

    /// The largest height the block's centre has reached above its resting height so far (m).
    pub fn max_lift(&self) -> f64 {
        self.max_lift
    }

    /// Ground truth of the grasp point.
    pub fn hand_position(&self) -> Vec3 {
        array(self.world.bodies[self.h.hand].translation())
    }

    /// Ground truth of the fingers' contact forces on the block (N), without sensor noise.
    pub fn finger_contact_forces(&self) -> [f64; 2] {
        self.h.finger_colliders.map(|collider| {
            self.world
                .narrow_phase
                .contact_pair(collider, self.h.block_collider)
                .map_or(0.0, |pair| pair.total_impulse_magnitude() as f64 / DT)
        })
    }

    /// Is the conveyor still driving the block?
    pub fn conveyor_running(&self) -> bool {
        self.conveyor.running
    }

    /// The arm controller (ARMCNT), read-only.
    pub fn arm(&self) -> &ArmController {
        &self.arm
    }

    /// The finger controller (FINGCNT), read-only.
    pub fn finger(&self) -> &FingerController {
        &self.finger
    }

    /// The eye controller (EYECNT), read-only.
    pub fn eye(&self) -> &EyeController {
        &self.eye
    }

    /// Hands a command to its controller. The returned id comes back in the command's completion, from
    /// a later [`Scene::step`] (even answers known at once, like `Unreachable`, arrive that way).
    pub fn command(&mut self, command: Command) -> Result<CommandId, SimError> {
        match command {
            Command::ArmMoveTo { target } => check_finite("arm target", target)?,
            Command::EyeLookAt { point } => {
                check_finite("eye point", point)?;
                let d = [point[0] - EYE_MOUNT[0], point[1] - EYE_MOUNT[1], point[2] - EYE_MOUNT[2]];
                if d.iter().all(|c| c.abs() < 1e-9) {
                    return Err(SimError::InvalidCommand("the eye cannot look at its own mount".into()));
                }
            }
            _ => {}
        }
        let id = CommandId(self.next_id);
        self.next_id += 1;
        let immediate = match command.controller() {
            ControllerKind::Arm => self.arm.command(id, command, &self.readings),
            ControllerKind::Finger => self.finger.command(id, command),
            ControllerKind::Eye => self.eye.command(id, command),
        };
        let controller = command.controller();
        self.pending.extend(immediate.into_iter().map(|(id, outcome)| (controller, id, outcome)));
        Ok(id)
    }

    /// The disturbance scenario: the grip slips. The fingers are forced open for 0.25 s whatever their
    /// command, then go back to it (a close then shuts on nothing if the block fell out).
    pub fn disturb_drop(&mut self) {
        self.slip_steps_left = (SLIP_DURATION / DT).round() as u32;
    }

    /// Advances one physics step (1/240 s) and returns the completions of commands that ended in it.
    pub fn step(&mut self) -> Vec<Completion> {
        self.actuate();
        self.world.step_with_events(&self.conveyor, &());
        self.steps += 1;
        self.readings = self.sense();
        self.perception.update(&self.readings);
        let block = self.block_state();
        self.max_lift = self.max_lift.max(block.position[2] - BLOCK_HALF);
        if self.conveyor.running && self.readings.finger_forces.iter().all(|f| *f >= FINGER_ENTER) {
            self.conveyor.running = false;
        }

        let time = self.time();
        let mut done: Vec<Completion> = std::mem::take(&mut self.pending)
            .into_iter()
            .map(|(controller, id, outcome)| Completion { id, controller, outcome, time })
            .collect();
        let checks = [
            (ControllerKind::Arm, self.arm.check(&self.readings)),
            (ControllerKind::Finger, self.finger.check(&self.readings)),
            (ControllerKind::Eye, self.eye.check(&self.readings)),
        ];
        for (controller, finished) in checks {
            if let Some((id, outcome)) = finished {
                done.push(Completion { id, controller, outcome, time });
            }
        }
        done
    }

    /// Steps for `seconds` of simulated time, returning every completion on the way.
    pub fn run_for(&mut self, seconds: f64) -> Vec<Completion> {
        let steps = (seconds / DT).round().max(0.0) as u64;
        (0..steps).flat_map(|_| self.step()).collect()
    }

    fn actuate(&mut self) {
        let (target, velocity) = self.arm.actuate(&self.readings);
        if let Some(joint) = self.world.impulse_joints.get_mut(self.h.gantry, true) {
            for (i, axis) in GANTRY_AXES.into_iter().enumerate() {
                let motor = &mut joint.data.motors[axis as usize];
                motor.target_pos = target[i] as f32;
                motor.target_vel = velocity[i] as f32;
            }
        }
        let gap = if self.slip_steps_left > 0 {
            self.slip_steps_left -= 1;
            FINGER_OPEN_GAP
        } else {
            self.finger.target_gap()
        };
        let q = gap / 2.0 + FINGER_HALF[0];
        for (side, handle) in [-1.0, 1.0].into_iter().zip(self.h.finger_joints) {
            if let Some(joint) = self.world.impulse_joints.get_mut(handle, true) {
                joint.data.motors[JointAxis::LinX as usize].target_pos = (side * q) as f32;
            }
        }
        self.eye.actuate(&self.readings);
    }

    fn sense(&mut self) -> Readings {
        let bodies = &self.world.bodies;
        let hand = &bodies[self.h.hand];
        let hand_position = array(hand.translation());
        let hand_velocity = array(hand.linvel());

        // The wrist sensor is the wrist motor's impulse: the solver writes back the last of its
        // SOLVER_ITERATIONS substeps, each DT / SOLVER_ITERATIONS long. It pushes the hand up (negative
        // along the joint axis, which points from hand to carriage).
        let wrist_impulse = self
            .world
            .impulse_joints
            .get(self.h.wrist)
            .map_or(0.0, |j| j.data.motors[JointAxis::LinX as usize].impulse);
        let wrist_up_force = -(wrist_impulse as f64) * SOLVER_ITERATIONS as f64 / DT;
        let hand_accel_z = (hand_velocity[2] - self.previous_hand_vz) / DT;
        self.previous_hand_vz = hand_velocity[2];
        let assembly_mass = HAND_MASS + 2.0 * FINGER_MASS;
        let wrist_load = wrist_up_force - assembly_mass * (GRAVITY + hand_accel_z);

        let finger_forces = self.finger_contact_forces();
        let finger_x = self.h.fingers.map(|f| bodies[f].translation().x as f64);
        let finger_vx = self.h.fingers.map(|f| bodies[f].linvel().x as f64);
        let finger_gap = finger_x[1] - finger_x[0] - 2.0 * FINGER_HALF[0];
        let finger_gap_rate = finger_vx[1] - finger_vx[0];

        let gaze = self.eye.gaze();
        let block = self.block_state();
        let (object_position, object_velocity) = if self.eye_sees(block.position, gaze) {
            (Some(self.noise.perturb(block.position, 0.002)), Some(self.noise.perturb(block.velocity, 0.005)))
        } else {
            (None, None)
        };
        let wrist_noise = self.noise.gauss(0.05);
        let finger_noise = [self.noise.gauss(0.05), self.noise.gauss(0.05)];
        Readings {
            time: self.time(),
            hand_position: self.noise.perturb(hand_position, 0.001),
            hand_velocity,
            wrist_load: wrist_load + wrist_noise,
            finger_forces: [
                (finger_forces[0] + finger_noise[0]).max(0.0),
                (finger_forces[1] + finger_noise[1]).max(0.0),
            ],
            finger_gap,
            finger_gap_rate,
            gaze,
            object_position,
            object_velocity,
        }
    }

    /// The eye sees the block when its centre is inside the field of view and the line of sight to it
    /// crosses no other body.
    fn eye_sees(&self, block: Vec3, gaze: [f64; 2]) -> bool {
        let to_block = [block[0] - EYE_MOUNT[0], block[1] - EYE_MOUNT[1], block[2] - EYE_MOUNT[2]];
        let distance = (to_block[0].powi(2) + to_block[1].powi(2) + to_block[2].powi(2)).sqrt();
        if distance < 1e-6 {
            return false;
        }
        let dir = gaze_direction(gaze);
        let cos = (dir[0] * to_block[0] + dir[1] * to_block[1] + dir[2] * to_block[2]) / distance;
        if cos < EYE_HALF_FOV.cos() {
            return false;
        }
        let unit = [to_block[0] / distance, to_block[1] / distance, to_block[2] / distance];
        let ray = Ray::new(vector(EYE_MOUNT), vector(unit));
        let filter = QueryFilter::default().exclude_collider(self.h.block_collider);
        let hit = self.world.query_pipeline_with_filter(filter).cast_ray(&ray, distance as f32, true);
        hit.is_none()
    }
}
