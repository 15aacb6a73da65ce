//! Integration tests of the robot: the KR5 and AG-95 URDFs against shared/FACTS.md, forward
//! kinematics at hand-computed configurations, IK round trips and rejections, bad input files.

use std::f64::consts::{FRAC_PI_2, PI};
use std::path::{Path, PathBuf};

use graspbench::math::{DPose3, DQuat, DVec3, rotation_angle_between};
use graspbench::robot::{ArmJoints, IkError, Robot, load_urdf};
use rand::{RngExt, SeedableRng};

fn asset(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots").join(name)
}

fn robot() -> Robot {
    Robot::load(&asset("kr5_ag95.toml")).expect("the KR5 setup loads")
}

fn deg(d: f64) -> f64 {
    d.to_radians()
}

fn assert_near(got: DVec3, want: DVec3, tol: f64, what: &str) {
    assert!((got - want).length() < tol, "{what}: got {got:?}, want {want:?}");
}

fn pose_error(a: &DPose3, b: &DPose3) -> (f64, f64) {
    ((a.translation - b.translation).length(), rotation_angle_between(a.rotation, b.rotation))
}

// ---------------------------------------------------------------------------------------------
// The arm URDF against FACTS section 1

#[test]
fn urdf_rs_reads_the_facts_joints_of_the_kr5() {
    let urdf = urdf_rs::read_file(asset("kr5_arc.urdf")).unwrap();
    // (name, parent, child, xyz, rpy, lower deg, upper deg, speed deg/s), FACTS section 1.
    type Row = (&'static str, &'static str, &'static str, [f64; 3], [f64; 3], f64, f64, f64);
    let facts: [Row; 6] = [
        ("a1", "base_link", "link_1", [0.0, 0.0, 0.400], [PI, 0.0, 0.0], -155.0, 155.0, 154.0),
        ("a2", "link_1", "link_2", [0.180, 0.0, 0.0], [FRAC_PI_2, 0.0, 0.0], -180.0, 65.0, 154.0),
        ("a3", "link_2", "link_3", [0.600, 0.0, 0.0], [0.0, 0.0, 0.0], -15.0, 158.0, 228.0),
        ("a4", "link_3", "link_4", [0.0, -0.120, 0.0], [0.0, -FRAC_PI_2, 0.0], -350.0, 350.0, 343.0),
        ("a5", "link_4", "link_5", [0.0, 0.0, -0.620], [0.0, FRAC_PI_2, 0.0], -130.0, 130.0, 384.0),
        ("a6", "link_5", "link_6", [0.0, 0.0, 0.0], [0.0, -FRAC_PI_2, 0.0], -350.0, 350.0, 721.0),
    ];
    for (name, parent, child, xyz, rpy, lower, upper, speed) in facts {
        let j = urdf.joints.iter().find(|j| j.name == name).unwrap_or_else(|| panic!("joint {name}"));
        assert_eq!(j.joint_type, urdf_rs::JointType::Revolute, "{name}");
        assert_eq!((j.parent.link.as_str(), j.child.link.as_str()), (parent, child), "{name}");
        for k in 0..3 {
            assert!((j.origin.xyz[k] - xyz[k]).abs() < 1e-12, "{name} xyz");
            assert!((j.origin.rpy[k] - rpy[k]).abs() < 1e-12, "{name} rpy");
        }
        assert_eq!(j.axis.xyz.0, [0.0, 0.0, 1.0], "{name} axis");
        assert!((j.limit.lower - deg(lower)).abs() < 1e-12, "{name} lower");
        assert!((j.limit.upper - deg(upper)).abs() < 1e-12, "{name} upper");
        assert!((j.limit.velocity - deg(speed)).abs() < 1e-12, "{name} velocity");
        assert!(j.limit.effort > 0.0, "{name} effort");
    }
    let fixed = |name: &str| urdf.joints.iter().find(|j| j.child.link == name).unwrap();
    let flange = fixed("flange");
    assert_eq!((flange.parent.link.as_str(), flange.joint_type.clone()), ("link_6", urdf_rs::JointType::Fixed));
    assert_eq!(flange.origin.xyz.0, [0.0, 0.0, -0.115]);
    assert_eq!(flange.origin.rpy.0, [0.0, FRAC_PI_2, -FRAC_PI_2]);
    let tool0 = fixed("tool0");
    assert_eq!(tool0.parent.link, "flange");
    assert_eq!(tool0.origin.xyz.0, [0.0; 3]);
    assert_eq!(tool0.origin.rpy.0, [0.0, FRAC_PI_2, 0.0]);
}

#[test]
fn arm_mass_is_about_127_kg_and_the_gripper_about_1_kg() {
    let arm = load_urdf(&asset("kr5_arc.urdf")).unwrap();
    assert!((arm.total_mass_kg() - 127.0).abs() < 0.5, "arm {} kg", arm.total_mass_kg());
    let gripper = load_urdf(&asset("ag95_gripper.urdf")).unwrap();
    // 1.0 kg AG-95 plus about 0.07 kg of camera.
    assert!((gripper.total_mass_kg() - 1.07).abs() < 0.05, "gripper {} kg", gripper.total_mass_kg());
    for link in arm.links.iter().chain(&gripper.links) {
        assert!(link.inertial.inertia.is_plausible(), "{}", link.name);
    }
}

#[test]
fn every_link_shape_meshes_and_arm_links_span_their_facts_sizes() {
    let robot = robot();
    for link in &robot.model.links {
        for s in link.collisions.iter().map(|c| &c.geometry).chain(link.visuals.iter().map(|v| &v.geometry)) {
            let mesh = s.to_trimesh().unwrap();
            assert!(mesh.volume_m3() > 0.0, "{}: {s:?}", link.name);
        }
        assert_eq!(link.collisions.len(), link.visuals.len(), "{}: visuals are the collision shapes", link.name);
    }
    // Bounding boxes of each link's collision shapes in its own frame against FACTS' mesh sizes.
    let facts = [
        ("base_link", [0.532, 0.376, 0.225]),
        ("link_1", [0.483, 0.466, 0.333]),
        ("link_2", [0.751, 0.208, 0.472]),
        ("link_3", [0.627, 0.279, 0.440]),
        ("link_4", [0.155, 0.132, 0.313]),
        ("link_5", [0.157, 0.097, 0.101]),
    ];
    for (name, size) in facts {
        let link = robot.model.link(name).unwrap();
        let mut all = graspbench::geometry::TriMesh::default();
        for c in &link.collisions {
            all.append(
                &c.geometry
                    .to_trimesh_with_segments(64)
                    .unwrap()
                    .transformed(&graspbench::math::to_f32(c.link_from_shape)),
            );
        }
        let got = all.aabb().extents();
        for k in 0..3 {
            let rel = (got[k] as f64 - size[k]).abs() / size[k];
            assert!(rel < 0.08, "{name} axis {k}: {:.3} m vs FACTS {:.3} m", got[k], size[k]);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Forward kinematics at hand-computed configurations

/// q = 0: the arm lies along +x. Wrist centre = (a1 + c2 + c3, 0, c1 - a2) = (0.18 + 0.6 + 0.62,
/// 0, 0.4 + 0.12) = (1.400, 0, 0.520); flange c4 = 0.115 further along +x: (1.515, 0, 0.520).
/// tool0's z points along +x, its x down.
#[test]
fn fk_at_zero_puts_the_flange_at_facts_position() {
    let robot = robot();
    let q = robot.joint_vector(&[0.0; 6], &[0.0, 0.0]);
    let flange = robot.base_from_link("flange", &q).unwrap();
    assert_near(flange.translation, DVec3::new(1.515, 0.0, 0.520), 1e-3, "flange");
    let wrist = robot.base_from_link("link_5", &q).unwrap();
    assert_near(wrist.translation, DVec3::new(1.400, 0.0, 0.520), 1e-3, "wrist centre");
    let frames = robot.frames(&[0.0; 6]);
    assert_near(frames.base_from_flange.translation, DVec3::new(1.515, 0.0, 0.520), 1e-9, "fast flange");
    assert_near(frames.base_from_tool0.rotation * DVec3::Z, DVec3::X, 1e-9, "tool z");
    assert_near(frames.base_from_tool0.rotation * DVec3::X, DVec3::NEG_Z, 1e-9, "tool x");
    // The fast path and the full tree agree.
    let poses = robot.link_poses(&q);
    let tcp = poses[robot.model.link_index("tcp").unwrap()];
    assert!(pose_error(&tcp, &frames.base_from_tcp).0 < 1e-12);
}

/// (q, flange position, tool z) worked out by hand:
/// - a1 = +90 deg: a1's origin is rpy (pi, 0, 0), so its z points down and +a1 turns the arm
///   clockwise seen from above: +x goes to -y. Flange (0, -1.515, 0.520), tool z -y.
/// - a2 = -90 deg: the upper arm points straight up. The shoulder is at (0.18, 0, 0.4), the
///   elbow 0.6 above it at (0.18, 0, 1.0); the forearm continues up 0.62 with its 0.12 offset,
///   which pointed up at q = 0, now pointing back (-x): wrist centre (0.18 - 0.12, 0, 1.62) =
///   (0.06, 0, 1.62), flange 0.115 above: (0.06, 0, 1.735), tool z +z.
/// - a2 = -90 deg, a3 = +90 deg: upper arm up, forearm folded forward to horizontal (positive
///   a3 folds it down relative to the upper arm): offset 0.12 up from the elbow (0.18, 0, 1.0),
///   then 0.62 along +x: wrist centre (0.80, 0, 1.12), flange (0.915, 0, 1.12), tool z +x.
/// - a5 = +90 deg: the hand tilts down about the wrist centre (1.4, 0, 0.52): flange
///   (1.4, 0, 0.405), tool z -z.
/// - a4 = +90 deg, a5 = +90 deg: a4 (sign -1 in OPW) turns the wrist so that a5 now tilts the
///   hand towards -y: flange (1.4, -0.115, 0.52), tool z -y.
#[test]
fn fk_matches_hand_computed_configurations() {
    let robot = robot();
    let cases: [([f64; 6], DVec3, DVec3); 5] = [
        ([90.0, 0.0, 0.0, 0.0, 0.0, 0.0], DVec3::new(0.0, -1.515, 0.520), DVec3::NEG_Y),
        ([0.0, -90.0, 0.0, 0.0, 0.0, 0.0], DVec3::new(0.06, 0.0, 1.735), DVec3::Z),
        ([0.0, -90.0, 90.0, 0.0, 0.0, 0.0], DVec3::new(0.915, 0.0, 1.12), DVec3::X),
        ([0.0, 0.0, 0.0, 0.0, 90.0, 0.0], DVec3::new(1.4, 0.0, 0.405), DVec3::NEG_Z),
        ([0.0, 0.0, 0.0, 90.0, 90.0, 0.0], DVec3::new(1.4, -0.115, 0.520), DVec3::NEG_Y),
    ];
    for (q_deg, flange, tool_z) in cases {
        let q: ArmJoints = q_deg.map(deg);
        let f = robot.frames(&q);
        assert_near(f.base_from_flange.translation, flange, 1e-3, &format!("flange at {q_deg:?}"));
        assert_near(f.base_from_tool0.rotation * DVec3::Z, tool_z, 1e-9, &format!("tool z at {q_deg:?}"));
        let full = robot.base_from_link("flange", &robot.joint_vector(&q, &[0.01, 0.02])).unwrap();
        assert!(pose_error(&full, &f.base_from_flange).0 < 1e-12);
        // The OPW closed form agrees with the URDF chain.
        let (dp, dr) = pose_error(&robot.ik.opw.forward(&q), &f.base_from_tool0);
        assert!(dp < 1e-9 && dr < 1e-9, "opw at {q_deg:?}: {dp} m {dr} rad");
    }
}

// ---------------------------------------------------------------------------------------------
// Inverse kinematics

fn random_configuration(robot: &Robot, rng: &mut rand_chacha::ChaCha8Rng) -> ArmJoints {
    std::array::from_fn(|i| {
        let l = robot.ik.limits[i];
        rng.random_range(l.lower..=l.upper)
    })
}

/// Away from singularities: the wrist not straight (a5 away from 0), the elbow not stretched or
/// folded, the wrist centre not over the a1 axis.
fn well_conditioned(robot: &Robot, q: &ArmJoints) -> bool {
    let opw = &robot.ik.opw;
    let theta = opw.theta_from_joints(q);
    let psi3 = opw.a2.atan2(opw.c3);
    let wrist = opw.wrist_centre(&opw.forward(q));
    theta[4].sin().abs() > 0.05 && (theta[2] + psi3).sin().abs() > 0.05 && wrist.truncate().length() > 0.05
}

#[test]
fn ik_round_trips_1000_random_reachable_poses() {
    let robot = robot();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20251);
    let (mut worst_p, mut worst_r, mut conditioned, mut found_original) = (0.0f64, 0.0f64, 0, 0);
    let mut counts = [0usize; 33];
    for _ in 0..1000 {
        let q = random_configuration(&robot, &mut rng);
        let target = robot.frames(&q).base_from_tool0;
        let sols = robot.solve_ik_all(&target).unwrap_or_else(|e| panic!("{q:?}: {e}"));
        counts[sols.len().min(32)] += 1;
        for s in &sols {
            assert!(robot.ik.within_limits(s), "{s:?} outside limits");
            let (dp, dr) = pose_error(&robot.frames(s).base_from_tool0, &target);
            worst_p = worst_p.max(dp);
            worst_r = worst_r.max(dr);
            assert!(dp < 1e-4 && dr < 0.01, "{q:?} -> {s:?}: {dp} m, {dr} rad");
        }
        let nearest = robot.solve_ik_nearest(&target, &q).unwrap();
        if well_conditioned(&robot, &q) {
            conditioned += 1;
            let max_diff = |s: &ArmJoints| s.iter().zip(&q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            if sols.iter().any(|s| max_diff(s) < 1e-6) {
                found_original += 1;
            }
            assert!(max_diff(&nearest) < 1e-6, "nearest to {q:?} is {nearest:?}");
        } else {
            let (dp, dr) = pose_error(&robot.frames(&nearest).base_from_tool0, &target);
            assert!(dp < 1e-4 && dr < 0.01, "nearest at a singularity: {dp} m, {dr} rad");
        }
    }
    println!("worst position error {worst_p:.3e} m, rotation {worst_r:.3e} rad");
    println!("{conditioned} well-conditioned samples, original found in {found_original}");
    println!(
        "solutions within limits per pose (count: poses): {:?}",
        counts.iter().enumerate().filter(|c| *c.1 > 0).collect::<Vec<_>>()
    );
    assert_eq!(found_original, conditioned);
    assert!(conditioned > 800, "{conditioned}");
}

#[test]
fn ik_takes_the_tcp_through_tool0_from_tcp() {
    let robot = robot();
    let q: ArmJoints = [0.4, -1.3, 1.6, 0.2, 1.0, -0.5];
    let frames = robot.frames(&q);
    assert!(pose_error(&robot.tool0_for_tcp(&frames.base_from_tcp), &frames.base_from_tool0).0 < 1e-12);
    let s = robot.solve_tcp_nearest(&frames.base_from_tcp, &[0.3, -1.2, 1.5, 0.0, 0.9, -0.4]).unwrap();
    let (dp, dr) = pose_error(&robot.frames(&s).base_from_tcp, &frames.base_from_tcp);
    assert!(dp < 1e-9 && dr < 1e-9);
}

#[test]
fn ik_uses_the_wrap_around_of_a4_and_a6_when_nearer() {
    let robot = robot();
    // a6 at 300 deg: the same pose as -60 deg, both within +-350 deg.
    let q: ArmJoints = [0.2, -1.0, 1.2, -0.3, 0.7, deg(300.0)];
    let target = robot.frames(&q).base_from_tool0;
    let sols = robot.solve_ik_all(&target).unwrap();
    assert!(sols.iter().any(|s| (s[5] - deg(300.0)).abs() < 1e-9));
    assert!(sols.iter().any(|s| (s[5] - deg(-60.0)).abs() < 1e-9));
    let near_300 = robot.solve_ik_nearest(&target, &[0.2, -1.0, 1.2, -0.3, 0.7, deg(290.0)]).unwrap();
    assert!((near_300[5] - deg(300.0)).abs() < 1e-9, "{near_300:?}");
    let near_0 = robot.solve_ik_nearest(&target, &[0.2, -1.0, 1.2, -0.3, 0.7, 0.0]).unwrap();
    assert!((near_0[5] - deg(-60.0)).abs() < 1e-9, "{near_0:?}");
}

#[test]
fn too_far_is_unreachable_with_distance_and_reach() {
    let robot = robot();
    let target = DPose3::from_parts(DVec3::new(1.8, 0.3, 0.5), DQuat::from_rotation_y(FRAC_PI_2));
    match robot.solve_ik_nearest(&target, &[0.0; 6]) {
        Err(IkError::Unreachable { distance_m, min_reach_m, reach_m }) => {
            // Reach from the shoulder: c2 + sqrt(a2^2 + c3^2) = 0.6 + 0.6315 m.
            assert!((reach_m - 1.2315).abs() < 1e-3, "{reach_m}");
            assert!(distance_m > reach_m && min_reach_m < reach_m);
            let msg = robot.solve_ik_all(&target).unwrap_err().to_string();
            assert!(msg.contains("unreachable"), "{msg}");
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
    let nan = DPose3::from_translation(DVec3::new(f64::NAN, 0.0, 0.0));
    assert_eq!(robot.solve_ik_all(&nan), Err(IkError::NonFinite));
}

#[test]
fn pose_reachable_only_outside_limits_names_the_joint() {
    let robot = robot();
    // a1 at 170 deg is beyond its 155 deg limit; the other shoulder branch (a1 = -10 deg,
    // reaching back over the shoulder) needs a2/a3 beyond theirs.
    let q: ArmJoints = [deg(170.0), -1.0, 1.0, 0.3, 0.5, 0.2];
    let target = robot.ik.opw.forward(&q);
    match robot.solve_ik_all(&target) {
        Err(IkError::OutsideLimits { joint, value_rad, lower_rad, upper_rad, solutions }) => {
            assert!(value_rad < lower_rad || value_rad > upper_rad, "{value_rad} in {lower_rad}..{upper_rad}");
            assert!(solutions >= 4);
            println!("outside limits: {joint} = {value_rad:.3} rad, limits {lower_rad:.3}..{upper_rad:.3}");
        }
        other => panic!("expected OutsideLimits, got {other:?}"),
    }
    // a5 beyond 130 deg on every branch: tool folded back towards the forearm.
    let q: ArmJoints = [0.0, -0.5, 0.5, 0.0, deg(150.0), 0.0];
    let err = robot.solve_ik_nearest(&robot.ik.opw.forward(&q), &[0.0; 6]).unwrap_err();
    assert!(matches!(err, IkError::OutsideLimits { .. }), "{err}");
    assert!(err.to_string().contains("outside joint limits"), "{err}");
}

/// With the base at the table's level (as scenarios place it), a top-down grasp 0.02 m above
/// the table keeps every link above the table: only the fingertips come near it (their ends
/// 0.01 m past the tcp), and no arm link comes lower than the gripper body.
#[test]
fn top_down_grasps_keep_the_arm_above_the_table() {
    let robot = robot();
    let home: ArmJoints = [0.0, deg(-90.0), deg(90.0), 0.0, deg(90.0), 0.0];
    let meshes: Vec<Vec<(DPose3, graspbench::geometry::TriMesh)>> = robot
        .model
        .links
        .iter()
        .map(|l| l.collisions.iter().map(|c| (c.link_from_shape, c.geometry.to_trimesh().unwrap())).collect())
        .collect();
    let (mut lowest_arm, mut lowest_gripper) = (f64::INFINITY, f64::INFINITY);
    for xi in 0..=6 {
        for yi in 0..=8 {
            for k in 0..8 {
                let (x, y, yaw) = (0.6 + 0.1 * xi as f64, -0.4 + 0.1 * yi as f64, PI * k as f64 / 8.0);
                let rot = DQuat::from_rotation_z(yaw) * DQuat::from_rotation_y(PI);
                let tcp = DPose3::from_parts(DVec3::new(x, y, 0.02), rot);
                let q = robot.solve_tcp_nearest(&tcp, &home).unwrap();
                let poses = robot.link_poses(&robot.joint_vector(&q, &[0.0475, 0.0475]));
                for (li, shapes) in meshes.iter().enumerate() {
                    for (link_from_shape, mesh) in shapes {
                        let base_from_shape = poses[li] * *link_from_shape;
                        let z = mesh
                            .positions
                            .iter()
                            .map(|p| (base_from_shape * p.as_dvec3()).z)
                            .fold(f64::INFINITY, f64::min);
                        if robot.is_gripper_link(li) {
                            lowest_gripper = lowest_gripper.min(z);
                        } else if robot.model.links[li].name != "base_link" {
                            lowest_arm = lowest_arm.min(z);
                        }
                    }
                }
            }
        }
    }
    println!("lowest gripper point {lowest_gripper:.4} m, lowest arm point {lowest_arm:.4} m");
    assert!((lowest_gripper - 0.01).abs() < 1e-6, "fingertip ends 0.01 m above the table: {lowest_gripper}");
    assert!(lowest_arm > 0.2, "arm links stay above the gripper: {lowest_arm}");
}

// ---------------------------------------------------------------------------------------------
// The gripper against FACTS section 2

#[test]
fn gripper_has_facts_stroke_force_length_and_camera() {
    let robot = robot();
    assert_eq!(robot.joint_names()[6..], ["finger_left_joint", "finger_right_joint"]);
    assert!((robot.gripper_stroke_m() - 0.095).abs() < 1e-12);
    for l in robot.finger_limits() {
        assert_eq!((l.lower, l.upper, l.effort), (0.0, 0.0475, 160.0));
        // A full open or close (one finger's 0.0475 m) in about 0.7 s.
        assert!((l.range() / l.velocity - 0.7).abs() < 0.02, "{} s", l.range() / l.velocity);
    }
    let pads: Vec<(&str, &str)> = robot
        .pads()
        .iter()
        .map(|p| {
            let link = &robot.model.links[p.link];
            (link.name.as_str(), link.collisions[p.collision].name.as_deref().unwrap())
        })
        .collect();
    assert_eq!(pads, [("finger_left", "left_pad"), ("finger_right", "right_pad")]);
    let gripper_links: Vec<&str> = (0..robot.model.links.len())
        .filter(|&i| robot.is_gripper_link(i))
        .map(|i| robot.model.links[i].name.as_str())
        .collect();
    assert_eq!(gripper_links, ["gripper_base", "finger_left", "finger_right", "tcp", "camera_color_optical_frame"]);
    let tcp = robot.tool0_from_tcp();
    assert!((0.19..=0.2).contains(&tcp.translation.z), "tcp {:?}", tcp.translation);
    assert!(tcp.translation.truncate().length() < 1e-12, "tcp on the approach axis");
    let camera = robot.tool0_from_camera();
    assert!(rotation_angle_between(DQuat::IDENTITY, camera.rotation) > 0.1, "optical frame is turned");
    assert!((camera.rotation * DVec3::Z - DVec3::Z).length() < 1e-12, "camera looks along the approach");

    // The fingers open along the gripper's +-y, pads facing each other.
    let q_open = robot.joint_vector(&[0.0; 6], &[0.0475, 0.0475]);
    let tool0 = robot.frames(&[0.0; 6]).base_from_tool0;
    let pad = |finger: &str, pad: &str| {
        let link = robot.model.link(finger).unwrap();
        let shape = link.collision(pad).unwrap();
        let base_from_pad = robot.base_from_link(finger, &q_open).unwrap() * shape.link_from_shape;
        tool0.inverse() * base_from_pad
    };
    let left = pad("finger_left", "left_pad");
    let right = pad("finger_right", "right_pad");
    let gap = left.translation.y - right.translation.y - 0.029; // centres minus the two half thicknesses
    assert!((gap - 0.095).abs() < 1e-9, "open gap {gap}");
    // Closed, the fingertip ends are 0.200 m from the mount (FACTS) and the pads touch.
    let q_closed = robot.joint_vector(&[0.0; 6], &[0.0, 0.0]);
    let tip = tool0.inverse() * robot.base_from_link("finger_left", &q_closed).unwrap();
    let shape = robot.model.link("finger_left").unwrap().collision("left_pad").unwrap();
    let graspbench::robot::Geometry::Box { size_m } = shape.geometry else { panic!("pads are boxes") };
    let tip_end = tip.translation.z + shape.link_from_shape.translation.z + 0.5 * size_m.z;
    assert!((tip_end - 0.200).abs() < 1e-9, "fingertip end at {tip_end}");
    assert!((size_m - DVec3::new(0.034, 0.029, 0.053)).length() < 1e-12);
}

/// The camera sees past the fingers: every corner of both fingers, open or closed, projects
/// below the bottom edge of the 640x480 colour image of FACTS section 3 (fx 613.8, fy 613.9,
/// cx 317.1, cy 248.8) and of the wider depth-native image (fx = fy = 382.6, cx 319.0,
/// cy 246.3). A box projects inside its corners' hull, so corners suffice.
#[test]
fn fingers_stay_out_of_the_camera_images() {
    let robot = robot();
    let tool0 = robot.frames(&[0.0; 6]).base_from_tool0;
    let camera_from_base = (tool0 * robot.tool0_from_camera()).inverse();
    let (mut colour_row, mut depth_row) = (f64::INFINITY, f64::INFINITY);
    for opening in [0.0, 0.02, 0.0475] {
        let q = robot.joint_vector(&[0.0; 6], &[opening, opening]);
        for finger in ["finger_left", "finger_right"] {
            let base_from_finger = robot.base_from_link(finger, &q).unwrap();
            for c in &robot.model.link(finger).unwrap().collisions {
                let graspbench::robot::Geometry::Box { size_m } = c.geometry else { panic!("finger boxes") };
                for corner in 0..8 {
                    let s = DVec3::new(
                        if corner & 1 == 0 { -0.5 } else { 0.5 },
                        if corner & 2 == 0 { -0.5 } else { 0.5 },
                        if corner & 4 == 0 { -0.5 } else { 0.5 },
                    );
                    let p = camera_from_base * (base_from_finger * c.link_from_shape * (s * size_m));
                    assert!(p.z > 0.0, "fingers are ahead of the camera");
                    colour_row = colour_row.min(613.9 * p.y / p.z + 248.8);
                    depth_row = depth_row.min(382.6 * p.y / p.z + 246.3);
                }
            }
        }
    }
    println!("fingers start at row {colour_row:.1} of the colour image, {depth_row:.1} of the depth image");
    assert!(colour_row >= 480.0, "colour image row {colour_row}");
    assert!(depth_row >= 480.0, "depth image row {depth_row}");
}

// ---------------------------------------------------------------------------------------------
// Bad input files

struct Fixture {
    _dir: tempfile::TempDir,
    setup: PathBuf,
}

/// A temporary copy of the robot setup, with `edit` applied to (file name, text) of each file.
fn fixture(edit: impl Fn(&str, String) -> String) -> Fixture {
    let dir = tempfile::tempdir().unwrap();
    for name in ["kr5_ag95.toml", "kr5_arc.urdf", "ag95_gripper.urdf"] {
        let text = std::fs::read_to_string(asset(name)).unwrap();
        std::fs::write(dir.path().join(name), edit(name, text)).unwrap();
    }
    let setup = dir.path().join("kr5_ag95.toml");
    Fixture { _dir: dir, setup }
}

fn load_error(edit: impl Fn(&str, String) -> String) -> graspbench::error::InputError {
    let f = fixture(edit);
    Robot::load(&f.setup).expect_err("the edited setup must be rejected")
}

#[test]
fn malformed_urdf_names_the_file() {
    let err = load_error(|name, text| if name == "kr5_arc.urdf" { text.replace("</joint>", "</joint") } else { text });
    assert!(err.file.ends_with("kr5_arc.urdf"), "{err}");
    assert_eq!(err.field, "xml", "{err}");
}

#[test]
fn joint_to_a_missing_link_names_the_joint() {
    let err = load_error(|name, text| {
        if name == "kr5_arc.urdf" {
            text.replace("<child link=\"link_4\"/>", "<child link=\"link_44\"/>")
        } else {
            text
        }
    });
    assert!(err.file.ends_with("kr5_arc.urdf"), "{err}");
    assert_eq!(err.field, "joint a4: child", "{err}");
    assert!(err.reason.contains("link_44"), "{err}");
}

#[test]
fn lower_above_upper_names_the_joint_limit() {
    let err = load_error(|name, text| {
        if name == "kr5_arc.urdf" { text.replace("lower=\"-0.2617993877991494\"", "lower=\"3.0\"") } else { text }
    });
    assert!(err.file.ends_with("kr5_arc.urdf"), "{err}");
    assert_eq!(err.field, "joint a3: limit", "{err}");
    assert!(err.reason.contains("greater than upper"), "{err}");
}

#[test]
fn negative_mass_names_the_link() {
    let err = load_error(|name, text| {
        if name == "ag95_gripper.urdf" {
            text.replacen("<mass value=\"0.075\"/>", "<mass value=\"-0.075\"/>", 1)
        } else {
            text
        }
    });
    assert!(err.file.ends_with("ag95_gripper.urdf"), "{err}");
    assert_eq!(err.field, "link finger_left: inertial mass", "{err}");
}

#[test]
fn setup_errors_name_the_setup_field() {
    let setup_edit = |from: &'static str, to: &'static str| {
        move |name: &str, text: String| if name == "kr5_ag95.toml" { text.replace(from, to) } else { text }
    };
    let cases = [
        (setup_edit("link = \"tool0\"", "link = \"tool9\""), "mount.link", "tool9"),
        (setup_edit("tcp_frame = \"tcp\"", "tcp_frame = \"tcpx\""), "tcp_frame", "tcpx"),
        (setup_edit("\"a3\"", "\"a33\""), "arm_joints[2]", "a33"),
        (setup_edit("c3 = 0.620", "c3 = 0.650"), "opw", "do not reproduce"),
        (setup_edit("\"a6\"]", "\"a1\"]"), "arm_joints[5]", "twice"),
        (setup_edit("\"right_pad\"", "\"right_finger_root2\""), "finger_pads[1]", "right_finger_root2"),
        (setup_edit("finger_pads = [\"left_pad\", \"right_pad\"]", ""), "", "finger_pads"),
        (setup_edit("c4 = 0.115", "c4 = 0.115\nc5 = 1.0"), "opw", "c5"),
        (
            setup_edit("sign_corrections = [-1, 1, 1, -1, 1, -1]", "sign_corrections = [-1, 1, 1, -1, 2, -1]"),
            "opw.sign_corrections",
            "1 or -1",
        ),
    ];
    for (edit, field, reason) in cases {
        let err = load_error(edit);
        assert!(err.file.ends_with("kr5_ag95.toml"), "{err}");
        assert!(err.field.starts_with(field), "{field}: {err}");
        assert!(err.to_string().contains(reason), "{reason}: {err}");
    }
}

// ---------------------------------------------------------------------------------------------
// Motion

/// A top-down grasp over the table in front of the robot: approach 0.10 m along the tool's z,
/// then lift 0.10 m. The arm follows the straight line within limits and speeds.
#[test]
fn straight_line_approach_and_lift_follow_the_line_within_limits() {
    use graspbench::robot::{CartesianMotion, CartesianOptions, CartesianPath, JointTrajectory, Profile};
    let robot = robot();
    // tcp z (the approach) pointing down, fingers opening along base y.
    let down = DQuat::from_rotation_y(PI);
    let grasp = DPose3::from_parts(DVec3::new(0.7, 0.1, 0.1), down);
    let pregrasp = grasp * DPose3::from_translation(DVec3::new(0.0, 0.0, -0.10));
    let lifted = DPose3::from_translation(DVec3::new(0.0, 0.0, 0.10)) * grasp;
    let home: ArmJoints = [0.0, deg(-90.0), deg(90.0), 0.0, deg(90.0), 0.0];
    let q_pre = robot.solve_tcp_nearest(&pregrasp, &home).unwrap();
    // Joint move home -> pregrasp at half speed.
    let limits: Vec<f64> = robot.ik.limits.iter().map(|l| l.velocity).collect();
    let to_pre = JointTrajectory::new(&home, &q_pre, &limits, 0.5, Profile::default());
    assert!(to_pre.duration_s() > 0.1 && to_pre.duration_s() < 10.0, "{} s", to_pre.duration_s());
    let options = CartesianOptions::default();
    let mut start = q_pre;
    for (from, to) in [(pregrasp, grasp), (grasp, lifted)] {
        let path = CartesianPath::new(from, to);
        let motion = CartesianMotion::plan(&robot.ik, &path, &robot.tool0_from_tcp(), &start, &options).unwrap();
        // 0.10 m at 0.10 m/s with a peak 1.25 times the mean: 1.25 s, unless joints are slower.
        assert!(motion.duration_s >= 1.25 - 1e-9, "{} s", motion.duration_s);
        let steps = 500;
        let dt = motion.duration_s / steps as f64;
        let mut prev = motion.arm_at(0.0);
        let mut worst_off_line = 0.0f64;
        for k in 1..=steps {
            let t = k as f64 * dt;
            let q = motion.arm_at(t);
            assert!(robot.ik.within_limits(&q));
            for i in 0..6 {
                let v = (q[i] - prev[i]).abs() / dt;
                assert!(v <= options.joint_speed_scale * robot.ik.limits[i].velocity * 1.01, "joint {i}: {v} rad/s");
            }
            let (dp, dr) = pose_error(&robot.frames(&q).base_from_tcp, &motion.tool_at(t));
            worst_off_line = worst_off_line.max(dp);
            assert!(dr < 0.01, "{dr} rad off the line");
            prev = q;
        }
        println!(
            "straight line: {:.3} s, {} waypoints, worst {:.2e} m off the line",
            motion.duration_s,
            motion.waypoints.len(),
            worst_off_line
        );
        assert!(worst_off_line < 1e-3, "{worst_off_line} m off the straight line");
        let end = robot.frames(motion.waypoints.last().unwrap()).base_from_tcp;
        assert!(pose_error(&end, &to).0 < 1e-9);
        start = *motion.waypoints.last().unwrap();
    }
}

/// Top-down grasps (approach straight down) at every yaw, over the region in front of the base
/// where scenarios place objects: 0.6 to 1.2 m ahead, up to 0.4 m to either side, 0.02 to 0.10 m
/// above the base's level. Closer than about 0.55 m the a3 limit (-15 deg) stops the forearm
/// folding far enough; at 0.3 m no yaw is reachable.
#[test]
fn top_down_grasps_in_front_of_the_base_are_reachable() {
    let robot = robot();
    let home: ArmJoints = [0.0, deg(-90.0), deg(90.0), 0.0, deg(90.0), 0.0];
    let top_down = |x: f64, y: f64, z: f64, yaw: f64| {
        DPose3::from_parts(DVec3::new(x, y, z), DQuat::from_rotation_z(yaw) * DQuat::from_rotation_y(PI))
    };
    let mut tried = 0;
    for xi in 0..=6 {
        for yi in 0..=8 {
            for z in [0.02, 0.05, 0.10] {
                for k in 0..8 {
                    let (x, y, yaw) = (0.6 + 0.1 * xi as f64, -0.4 + 0.1 * yi as f64, PI * k as f64 / 8.0);
                    let tcp = top_down(x, y, z, yaw);
                    let q = robot
                        .solve_tcp_nearest(&tcp, &home)
                        .unwrap_or_else(|e| panic!("({x}, {y}, {z}) yaw {yaw}: {e}"));
                    assert!(pose_error(&robot.frames(&q).base_from_tcp, &tcp).0 < 1e-9);
                    tried += 1;
                }
            }
        }
    }
    assert_eq!(tried, 7 * 9 * 3 * 8);
    let err = robot.solve_tcp_nearest(&top_down(0.3, 0.0, 0.05, 0.0), &home).unwrap_err();
    match &err {
        IkError::OutsideLimits { joint, .. } => assert_eq!(joint, "a3", "{err}"),
        other => panic!("expected OutsideLimits, got {other:?}"),
    }
}
