//! The rapier world: kinematics, inverse kinematics, settling, snapshots, grasps.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use vantage_physics::{MotionConfig, World};
use vantage_scene::camera::Table;
use vantage_scene::objects::{library, ObjectModel, Part, PoseSampler, Split};
use vantage_scene::rng::Rng;
use vantage_scene::viewsphere::{View, Viewsphere, ViewsphereConfig};
use vantage_schemas::Direction;

fn world() -> World {
    World::new(MotionConfig::default(), Table::default()).unwrap()
}

fn sphere() -> Viewsphere {
    Viewsphere::new(Point3::new(0.0, 0.0, 0.06), ViewsphereConfig::default())
}

#[test]
fn an_observer_that_says_stop_halts_a_driven_move_and_the_next_one_runs() {
    let vs = sphere();
    let mut w = world();
    let start = View {
        theta_rad: 0.0,
        phi_rad: 0.6,
    };
    w.move_camera(&vs.camera_pose(&start), true).unwrap();
    let told = std::rc::Rc::new(std::cell::Cell::new(0));
    let seen = std::rc::Rc::clone(&told);
    // Told every 20 ms of simulated time: stop at the fourth report.
    w.set_observer(Some(Box::new(move |_| {
        seen.set(seen.get() + 1);
        seen.get() < 4
    })));
    let goal = View {
        theta_rad: 0.35,
        phi_rad: 0.6,
    };
    let from = vs.direction_to(&Point3::from(w.camera_pose().translation.vector));
    let arc = vs.arc(&from, &goal, 2.0);
    let t0 = w.time_s();
    match w.move_camera_along(&arc) {
        Err(vantage_physics::MoveError::Halted { after_s }) => {
            assert!((after_s - (w.time_s() - t0)).abs() < 1e-9);
            assert!(after_s < 0.1, "stopped at once, not at the end: {after_s}");
        }
        other => panic!("not halted: {other:?}"),
    }
    assert_eq!(told.get(), 4);
    // Halted, the world does not step; cleared, the next move runs to its end.
    let t = w.time_s();
    assert!(w.halted());
    w.run(10);
    assert_eq!(w.time_s(), t);
    w.clear_halt();
    w.set_observer(Some(Box::new(|_| true)));
    let from = vs.direction_to(&Point3::from(w.camera_pose().translation.vector));
    let r = w.move_camera_along(&vs.arc(&from, &goal, 2.0)).unwrap();
    assert!(r.error_m <= 0.005, "{r:?}");
}

#[test]
fn forward_kinematics_matches_rapier() {
    let mut w = world();
    let mut rng = Rng::new(2);
    for _ in 0..20 {
        let q: [f64; 6] = std::array::from_fn(|i| {
            let [lo, hi] = w.config.arm.limits_rad[i];
            rng.range(lo, hi)
        });
        w.set_joints_kinematic(&q);
        let a = w.flange_pose();
        let b = w.flange_fk(&q);
        assert!((a.translation.vector - b.translation.vector).norm() < 1e-5);
        assert!(a.rotation.angle_to(&b.rotation) < 1e-5);
    }
}

#[test]
fn the_camera_reaches_viewsphere_poses_within_5_mm_and_2_degrees() {
    // Episodes as the supervisor runs them: an initial view, then steps, each
    // driven by the joint motors while physics steps.
    let vs = sphere();
    let mut rng = Rng::new(7);
    let mut moves = 0;
    for _ in 0..3 {
        let mut w = world();
        let mut view = vs.initial_view(&mut rng);
        let target = vs.camera_pose(&view);
        let r = w.move_camera(&target, false).unwrap();
        assert!(r.error_m <= 0.005 && r.error_deg <= 2.0, "{r:?}");
        for _ in 0..4 {
            let d = Direction::ALL[rng.below(8)];
            let out = vs
                .move_or_replace(&view, d, &mut rng, |v| w.reachable(&vs.camera_pose(v)))
                .unwrap();
            view = out.view();
            let target = vs.camera_pose(&view);
            w.move_camera(&target, false).unwrap();
            let reached = w.camera_pose();
            let err_m = (reached.translation.vector - target.translation.vector).norm();
            let err_deg = reached.rotation.angle_to(&target.rotation).to_degrees();
            assert!(err_m <= 0.005 && err_deg <= 2.0, "{err_m} m, {err_deg} deg");
            moves += 1;
        }
    }
    assert_eq!(moves, 12);
}

#[test]
fn most_of_the_workspace_band_is_reachable_and_unreachable_is_reported() {
    let mut w = world();
    let vs = sphere();
    let mut rng = Rng::new(3);
    let n = 400;
    let mut ok = 0;
    for _ in 0..n {
        let v = View {
            theta_rad: rng.range(-std::f64::consts::PI, std::f64::consts::PI),
            // Uniform over the band's area, not its angles.
            phi_rad: rng
                .range(80f64.to_radians().cos(), 5f64.to_radians().cos())
                .acos(),
        };
        ok += w.reachable(&vs.camera_pose(&v)) as usize;
    }
    let share = ok as f64 / n as f64;
    eprintln!("reachable share of the viewsphere band: {share:.3} ({ok}/{n})");
    assert!(share >= 0.95, "{share}");
    // A camera 2 m away from the base is out of reach, and says so.
    let far = Isometry3::translation(2.0, 0.0, 0.3);
    let e = w.move_camera_report(&far);
    assert!(e.contains("unreachable"), "{e}");
}

#[test]
fn every_object_settles_in_every_sampled_pose() {
    let sampler = PoseSampler::default();
    let mut rng = Rng::new(5);
    for object in library() {
        let mut w = world();
        for _ in 0..4 {
            let pose = sampler.sample(&object, &mut rng).unwrap();
            let settled = w
                .spawn_object(&object, &pose.iso)
                .unwrap_or_else(|e| panic!("{} {}: {e}", object.name, pose.rest_name));
            let (lin, ang) = w.object_speed().unwrap();
            assert!(lin < 2e-3 && ang < 2e-2, "{}: {lin} {ang}", object.name);
            // It rests on the table, not in it and not above it.
            let placed = object.mesh.transformed(&settled.cast::<f32>());
            let (lo, _) = placed.aabb().unwrap();
            assert!(
                lo.z > -0.004 && lo.z < 0.006,
                "{} {}: lowest point at {} m",
                object.name,
                pose.rest_name,
                lo.z
            );
        }
    }
}

#[test]
fn snapshot_then_restore_gives_the_same_trajectory() {
    let mut w = world();
    let object = library().into_iter().find(|o| o.name == "drill").unwrap();
    let mut rng = Rng::new(8);
    let pose = PoseSampler::default().sample(&object, &mut rng).unwrap();
    w.spawn_object(&object, &pose.iso).unwrap();
    let snap = w.snapshot().unwrap();
    // Move the arm and push physics on: a trajectory.
    let target = sphere().camera_pose(&View {
        theta_rad: 0.4,
        phi_rad: 0.8,
    });
    w.move_camera(&target, false).unwrap();
    w.run(100);
    let (a_arm, a_obj, a_t) = (w.joints(), w.object_pose().unwrap(), w.time_s());
    w.restore(&snap).unwrap();
    w.move_camera(&target, false).unwrap();
    w.run(100);
    let (b_arm, b_obj, b_t) = (w.joints(), w.object_pose().unwrap(), w.time_s());
    assert_eq!(a_t, b_t);
    assert_eq!(a_arm, b_arm, "the arm followed another trajectory");
    assert_eq!(a_obj, b_obj, "the object followed another trajectory");
}

fn top_down(x: f64, y: f64, z: f64, yaw: f64) -> Isometry3<f64> {
    // Gripper frame: x closing, z approach (down), so a rotation of pi about x, then yaw.
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    )
}

#[test]
fn a_box_grasped_across_opposite_faces_is_lifted_and_held() {
    let mut w = world();
    let object = library()
        .into_iter()
        .find(|o| o.name == "test_square_prism")
        .unwrap();
    w.spawn_object(&object, &Isometry3::translation(0.0, 0.0, 0.002))
        .unwrap();
    // 60 x 60 x 120 mm: pads on the x faces, 17 mm below the top (the palm clears it).
    let out = w
        .execute_grasp(&top_down(0.0, 0.0, 0.103, 0.0), 0.06)
        .unwrap();
    assert!(out.held, "{out:?}");
    assert!(out.lift_m > 0.09, "{out:?}");
}

#[test]
fn a_thin_walled_bowl_pinched_across_its_rim_is_lifted_without_pivoting() {
    // The test bowl: 160 mm across, 70 mm tall, a 5 mm wall whose flare is
    // vertical at the rim. Pads centred 5 mm below the rim, on the middle of
    // one of physics' 20 slabs a ring (0 and 18 degrees) and on the ridge
    // between two (9 degrees): the bowl's centre of mass, 80 mm away, rises
    // with the gripper. With the wall one cone from base to rim, the pads
    // met it at 27 degrees and the bowl pivoted out of them. Pads centred
    // 10 mm or more below the rim reach the slanting wall and the bowl
    // pivots 20 mm or more out of the lift (docs/results.md, "Thin walls").
    let object = library()
        .into_iter()
        .find(|o| o.name == "test_bowl")
        .unwrap();
    for degrees in [0.0f64, 9.0, 18.0] {
        let yaw = degrees.to_radians();
        let mut w = world();
        w.spawn_object(&object, &Isometry3::translation(0.0, 0.0, 0.002))
            .unwrap();
        let r = 0.0775;
        let out = w
            .execute_grasp(&top_down(r * yaw.cos(), r * yaw.sin(), 0.065, yaw), 0.005)
            .unwrap();
        assert!(out.held, "{degrees} degrees: {out:?}");
        assert!(out.lift_m > 0.08, "{degrees} degrees: {out:?}");
    }
}

#[test]
fn a_rod_pinched_at_its_equator_is_held_and_pinched_by_the_pad_edges_it_squeezes_out() {
    // A 40 mm rod lying on the table, pinched from above with 40 N a finger
    // by 40 mm deep pads. With the gripper centre 3 mm above the rod's axis
    // the pads reach past its equator: held. 25 mm above, the pads' lower
    // edges touch it 5 mm above the axis, where its normals are 14 degrees
    // off the closing axis, well inside the friction cone of 0.8 (38.7
    // degrees): held. 40 mm above, the edges reach only the rod's top,
    // where its normals are 90 degrees off: the rod squeezes out from under
    // the pads, while they close (missed) or once they have (slipped).
    // (Between the two the outcome turns on how far the soft contacts let
    // the pad edges sink into the rod, which rapier does not model as a
    // real pad's rubber does: 26 and 30 mm above hold, 28 mm, at 24
    // degrees and nominally inside the cone, slips; from 32 mm the rod
    // squeezes out as the fingers close.)
    let rod = ObjectModel {
        name: "rod".into(),
        split: Split::Test,
        description: "rod".into(),
        mesh: vantage_scene::mesh::Mesh::cylinder(0.02, 0.15, 32),
        parts: vec![Part::Cylinder {
            radius: 0.02,
            half_height: 0.075,
            pose: Isometry3::translation(0.0, 0.0, 0.075),
        }],
        rests: vec![],
        mass_kg: 0.15,
    };
    let lying = Isometry3::from_parts(
        Translation3::new(0.0f32, 0.075, 0.0205),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f32::consts::FRAC_PI_2),
    );
    for (height, should_hold) in [(0.003, true), (0.025, true), (0.040, false)] {
        let mut w = World::new(
            MotionConfig {
                grip_force_n: 40.0,
                ..Default::default()
            },
            Table::default(),
        )
        .unwrap();
        w.spawn_object(&rod, &lying).unwrap();
        let axis_z = w.object_pose().unwrap().translation.z;
        let out = w
            .execute_grasp(&top_down(0.0, 0.0, axis_z + height, 0.0), 0.04)
            .unwrap();
        assert_eq!(
            out.held, should_hold,
            "gripper centre {height} m above the axis: {out:?}"
        );
        if !should_hold {
            assert!(
                matches!(
                    out.failure,
                    Some(vantage_physics::Failure::Slipped | vantage_physics::Failure::Missed)
                ),
                "{out:?}"
            );
        }
    }
}

#[test]
fn realtime_paces_steps_to_the_wall_clock_and_lockstep_does_not() {
    let config = MotionConfig {
        clock: vantage_physics::Clock::Realtime,
        ..Default::default()
    };
    let mut w = World::new(config, Table::default()).unwrap();
    let steps = (0.25 / config.dt_s).round() as u64;
    let t = std::time::Instant::now();
    w.run(steps);
    let wall = t.elapsed().as_secs_f64();
    assert!(
        wall >= 0.24,
        "{steps} realtime steps of {} s took {wall} s",
        config.dt_s
    );
    let mut w = world();
    let t = std::time::Instant::now();
    w.run(steps);
    // Lockstep runs the same simulated quarter second far faster than that.
    assert!(t.elapsed().as_secs_f64() < wall);
    assert!((w.time_s() - 0.25).abs() < 1e-9);
}

fn block(name: &str, half: [f32; 3], mass_kg: f32) -> ObjectModel {
    let half = Vector3::from(half);
    let pose = Isometry3::translation(0.0, 0.0, half.z);
    ObjectModel {
        name: name.into(),
        split: Split::Test,
        description: name.into(),
        mesh: vantage_scene::mesh::Mesh::cuboid(half).transformed(&pose),
        parts: vec![Part::Cuboid { half, pose }],
        rests: vec![],
        mass_kg,
    }
}

#[test]
fn a_heavy_block_slips_from_a_weak_grip_and_a_firm_grip_holds_it() {
    // A 30 x 60 x 100 mm block of 2 kg, pinched across its 30 mm: the pads
    // carry its 19.6 N by friction (pad on object 0.8), so the grip can
    // hold from 2 x 0.8 x F = 19.6 N, F = 12.3 N a finger. rapier's soft
    // friction creeps under a load near its limit (measured: 13 N slips,
    // 20 N creeps 22 mm over the 1 s lift and 1 s hold), so the firm grip
    // here has a margin of 2.4.
    let heavy = block("heavy", [0.015, 0.03, 0.05], 2.0);
    for (force, should_hold) in [(5.0, false), (10.0, false), (30.0, true), (70.0, true)] {
        let mut w = World::new(
            MotionConfig {
                grip_force_n: force,
                ..Default::default()
            },
            Table::default(),
        )
        .unwrap();
        w.spawn_object(&heavy, &Isometry3::translation(0.0, 0.0, 0.002))
            .unwrap();
        let out = w
            .execute_grasp(&top_down(0.0, 0.0, 0.08, 0.0), 0.03)
            .unwrap();
        let pressed = w.finger_forces();
        eprintln!("{force} N: {out:?}, pads pressing {pressed:?} N");
        assert_eq!(out.held, should_hold, "{force} N a finger: {out:?}");
        if should_hold {
            // The grip is force-controlled: the pads press with the set force
            // (within a fifth, as rapier's solver resolves it in one step).
            assert!(
                pressed.iter().all(|f| (f - force).abs() < 0.2 * force),
                "{pressed:?}"
            );
        }
    }
}

/// Writes `mesh` as an OBJ file and loads it as a user's mesh would be.
fn as_user_mesh(name: &str, mesh: &vantage_scene::mesh::Mesh) -> ObjectModel {
    use std::fmt::Write;
    let mut text = String::new();
    for v in &mesh.vertices {
        let _ = writeln!(text, "v {} {} {}", v.x, v.y, v.z);
    }
    for t in &mesh.triangles {
        let _ = writeln!(text, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    let dir = std::env::temp_dir().join(format!("vantage-rests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.obj"));
    std::fs::write(&path, text).unwrap();
    vantage_scene::objects::from_mesh(&path, 1.0).unwrap()
}

/// A mug: a 3 mm walled cup 80 mm across and 90 mm tall, and a handle of
/// three 10 mm bars on its side (overlapping the wall: not watertight).
fn mug() -> vantage_scene::mesh::Mesh {
    use vantage_scene::mesh::Mesh;
    let (r, h, wall, base) = (0.04f32, 0.09f32, 0.004f32, 0.008f32);
    let mut m = Mesh::revolve(
        &[
            (0.0, 0.0),
            (r, 0.0),
            (r, h),
            (r - wall, h),
            (r - wall, base),
            (0.0, base),
        ],
        32,
    );
    for (half, c) in [
        ([0.015, 0.006, 0.006], [r + 0.012, 0.0, 0.075]),
        ([0.015, 0.006, 0.006], [r + 0.012, 0.0, 0.025]),
        ([0.006, 0.006, 0.031], [r + 0.024, 0.0, 0.05]),
    ] {
        let bar = Mesh::cuboid(Vector3::from(half));
        m.append(&bar.transformed(&Isometry3::translation(c[0], c[1], c[2])));
    }
    m
}

#[test]
fn a_mug_loaded_as_a_user_mesh_is_grasped_across_its_wall() {
    // The mug's convex parts keep its hollow: pads straddling its 4 mm wall
    // at the rim, opposite the handle, close on the wall and lift it. As one
    // convex hull the top would be a solid disc the inner pad lands on.
    let object = as_user_mesh("mug-wall", &mug());
    let mut w = world();
    w.spawn_object(&object, &Isometry3::translation(0.0, 0.0, 0.002))
        .unwrap();
    let c = w.object_pose().unwrap().translation.vector;
    let out = w
        .execute_grasp(&top_down(c.x - 0.038, c.y, c.z + 0.085, 0.0), 0.004)
        .unwrap();
    assert!(out.held, "{out:?}");
    assert!(out.lift_m > 0.08, "{out:?}");
}

#[test]
fn meshes_get_their_hulls_stable_rests_and_settle_in_every_one_of_them() {
    use vantage_scene::mesh::Mesh;
    // A torus: a 12 mm tube on a 30 mm circle, revolved from a closed loop.
    let tube: Vec<(f32, f32)> = (0..=16)
        .map(|k| {
            let a = k as f32 / 16.0 * std::f32::consts::TAU;
            (0.03 + 0.012 * a.cos(), 0.012 + 0.012 * a.sin())
        })
        .collect();
    let cone = Mesh::revolve(&[(0.0, 0.0), (0.035, 0.0), (0.0, 0.08)], 32);
    let shapes = [
        ("cube", Mesh::cuboid(Vector3::new(0.025, 0.025, 0.025))),
        ("cylinder", Mesh::cylinder(0.025, 0.10, 32)),
        ("cone", cone),
        ("torus", Mesh::revolve(&tube, 32)),
        ("mug", mug()),
        // Long and thin: with rapier's tolerances scaled to 10 cm bodies (a
        // length unit of 0.1) this bar fell through the table. (A 12 mm
        // 15-sided prism 140 mm long comes to rest on its side, but from
        // one of its rests rolls a facet on, 28 degrees: not checked here.)
        ("bar", Mesh::cuboid(Vector3::new(0.005, 0.005, 0.15))),
    ];
    let config = MotionConfig::default();
    for (name, mesh) in shapes {
        let object = as_user_mesh(name, &mesh);
        let total: f32 = object.rests.iter().map(|r| r.weight).sum();
        assert!((total - 1.0).abs() < 1e-3, "{name}: weights sum to {total}");
        let standing = |r: &vantage_scene::objects::Rest| {
            (r.rotation.inverse() * -Vector3::z()).z.abs() > 0.99
        };
        let share = |f: &dyn Fn(&vantage_scene::objects::Rest) -> bool| -> f32 {
            object.rests.iter().filter(|r| f(r)).map(|r| r.weight).sum()
        };
        eprintln!(
            "{name}: {} convex parts, {} rests, {:.0}% on an end",
            object.parts.len(),
            object.rests.len(),
            share(&standing) * 100.0
        );
        match name {
            "cube" => assert_eq!(object.rests.len(), 6),
            // Each cap subtends 2 pi (1 - 50 / sqrt(50^2 + 25^2)) sr of the
            // sphere from the centre: 5.3% of drops.
            "cylinder" => assert!((share(&standing) - 0.106).abs() < 0.01),
            // Concave: the mug keeps its hollow as separate wall parts, the
            // torus its hole.
            "mug" | "torus" => assert!(object.parts.len() > 3, "{name}"),
            _ => {}
        }
        // Every rest settles within the settle time and stays put, round
        // many-sided bases too (a standing cylinder, cone or mug rocked and
        // slid for more than 5 s while rapier recycled contacts over 5 cm of
        // drift: see World::new).
        for rest in &object.rests {
            let mut w = world();
            let placed = object.mesh.transformed(&Isometry3::from_parts(
                Translation3::identity(),
                rest.rotation,
            ));
            let lift = 0.002 - placed.aabb().unwrap().0.z;
            let pose = Isometry3::from_parts(Translation3::new(0.0, 0.0, lift), rest.rotation);
            let t0 = w.time_s();
            let settled = w
                .spawn_object(&object, &pose)
                .unwrap_or_else(|e| panic!("{name} {}: {e}", rest.name));
            assert!(w.time_s() - t0 <= config.settle_max_s);
            let turned = settled
                .rotation
                .cast::<f32>()
                .angle_to(&rest.rotation)
                .to_degrees();
            // The mug's three rests of 2% on a hull face spanning handle and
            // cup roll 80 to 92 degrees into another: its convex parts touch
            // that face only at its edges. Every rest of 5% or more stays.
            assert!(
                turned < 10.0 || rest.weight < 0.05,
                "{name} {}: turned {turned} degrees",
                rest.name
            );
        }
    }
}

#[test]
fn every_move_between_neighbouring_views_of_the_band_is_continuous_within_limits_and_clear() {
    let mut w = world();
    let prism = library()
        .into_iter()
        .find(|o| o.name == "test_square_prism")
        .unwrap();
    w.spawn_object(&prism, &Isometry3::translation(0.0, 0.0, 0.08))
        .unwrap();
    let vs = sphere();
    let limits = w.config.arm.limits_rad;
    let (mut arcs, mut joints, mut timed) = (0, 0, 0);
    for k in 0..12 {
        for phi in [5.0f64, 20.0, 35.0, 50.0, 65.0, 80.0] {
            let from = View {
                theta_rad: (k as f64 * 30.0).to_radians(),
                phi_rad: phi.to_radians(),
            };
            for d in Direction::ALL {
                let to = vs.step(&from, d);
                // Targets outside the band or the arm's reach are refused
                // before any move (move_or_replace).
                if !vs.in_workspace(&to) || !w.reachable(&vs.camera_pose(&to)) {
                    continue;
                }
                w.set_joints_kinematic(&vantage_physics::HOME);
                w.move_camera(&vs.camera_pose(&from), true).unwrap();
                let arc = vs.arc(&from.unit(), &to, 2.0);
                let plan = w
                    .plan_camera_move(&arc)
                    .unwrap_or_else(|e| panic!("{from:?} {d:?}: {e}"));
                for q in &plan.path {
                    for (a, [lo, hi]) in q.iter().zip(limits) {
                        assert!(*a >= lo - 1e-9 && *a <= hi + 1e-9, "{q:?}");
                    }
                }
                assert!(w.path_clear(&plan.path).is_ok());
                match plan.route {
                    vantage_physics::Route::Arc => {
                        arcs += 1;
                        // The camera stays on the sphere looking at its
                        // centre, and the joints move a little at a time.
                        let mut last = w.joints();
                        for q in &plan.path {
                            let cam = w.flange_fk(q) * w.design.camera_in_flange();
                            let r = (cam.translation.vector - vs.centre.coords).norm();
                            assert!((r - 0.40).abs() < 1e-3, "{r} m from the centre");
                            let forward = cam.rotation * Vector3::z();
                            let to_centre = (vs.centre.coords - cam.translation.vector).normalize();
                            assert!(
                                forward.angle(&to_centre) < 0.01,
                                "{from:?} {d:?}: looks {} rad off",
                                forward.angle(&to_centre)
                            );
                            let step = (0..6).map(|i| (q[i] - last[i]).abs()).fold(0.0, f64::max);
                            assert!(step < 0.2, "{from:?} {d:?}: a joint jumps {step} rad");
                            last = *q;
                        }
                        let end = w.flange_fk(plan.path.last().unwrap());
                        let goal = w.flange_for_camera(arc.last().unwrap());
                        assert!((end.translation.vector - goal.translation.vector).norm() < 1e-6);
                    }
                    _ => joints += 1,
                }
                // Drive some of them: the move takes its profile's time.
                if (k + d.index()) % 7 == 0 {
                    let r = w.move_camera_along(&arc).unwrap();
                    let off = (r.sim_s - r.planned_s).abs() / r.planned_s;
                    assert!(off <= 0.10, "{from:?} {d:?}: {r:?}");
                    timed += 1;
                }
            }
        }
    }
    // Joint paths only where the arc passes the wrist over the base axis
    // (the yaw's singularity, views 5 degrees from the pole).
    assert!(arcs > 5 * joints, "{arcs} arcs, {joints} joint paths");
    assert!(timed >= 30, "{timed}");
}
