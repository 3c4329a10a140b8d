//! Perception on clouds from the simulated world: settled objects, the depth camera.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use vantage_perception::fusion::DepthView;
use vantage_perception::{synthesize, Fusion, FusionConfig, GraspConfig, GraspError};
use vantage_physics::{MotionConfig, World};
use vantage_scene::camera::{CameraConfig, DepthFrame, Renderer, Scene, Table};
use vantage_scene::objects::library;
use vantage_scene::rng::Rng;
use vantage_scene::viewsphere::{View, Viewsphere, ViewsphereConfig};

fn view<'a>(frame: &'a DepthFrame, r: &Renderer) -> DepthView<'a> {
    let i = r.intrinsics();
    DepthView {
        width: frame.width,
        height: frame.height,
        fx: i.fx,
        fy: i.fy,
        cx: i.cx,
        cy: i.cy,
        depth: &frame.depth_m,
        camera_pose: frame.camera_pose,
        min_range_m: r.config.min_range_m,
        max_range_m: r.config.max_range_m,
    }
}

/// A settled object and its scene.
/// The 50 x 50 x 150 mm square prism settled lying along y (its long faces
/// look to +x and -x), a renderer and an empty fusion.
fn lying_square_prism() -> (Scene, Renderer, Fusion) {
    let lying = Isometry3::from_parts(
        Translation3::new(0.0, 0.075, 0.027),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f32::consts::FRAC_PI_2),
    );
    (
        settled("square_prism", lying),
        Renderer::new(CameraConfig::default()).unwrap(),
        Fusion::new(FusionConfig::default()),
    )
}

/// The fused cloud of `views` on a sphere centred 30 mm over the table's
/// centre, taken in order.
fn fuse_views(
    scene: &mut Scene,
    renderer: &mut Renderer,
    fusion: &mut Fusion,
    views: &[View],
) -> vantage_perception::FusionOutput {
    let sphere = Viewsphere::new(Point3::new(0.0, 0.0, 0.03), ViewsphereConfig::default());
    let mut out = None;
    for v in views {
        let frame = renderer
            .render(scene, &sphere.camera_pose(v), &mut Rng::new(0))
            .unwrap();
        out = Some(fusion.add(&view(&frame, renderer)).unwrap());
    }
    out.expect("at least one view")
}

fn settled(name: &str, pose: Isometry3<f32>) -> Scene {
    let object = library().into_iter().find(|o| o.name == name).unwrap();
    let mut world = World::new(MotionConfig::default(), Table::default()).unwrap();
    let rest = world.spawn_object(&object, &pose).unwrap();
    Scene::new(
        Table::default(),
        object.mesh.transformed(&rest.cast::<f32>()),
    )
    .unwrap()
}

#[test]
fn a_noisy_table_gives_the_plane_within_1_mm_and_half_a_degree_and_keeps_the_object() {
    let mut scene = settled("test_square_prism", Isometry3::translation(0.0, 0.0, 0.002));
    let sphere = Viewsphere::new(Point3::new(0.0, 0.0, 0.06), ViewsphereConfig::default());
    let pose = sphere.camera_pose(&View {
        theta_rad: 0.5,
        phi_rad: 50f64.to_radians(),
    });
    let mut cfg = CameraConfig::default();
    cfg.noise.enabled = true;
    let mut noisy = Renderer::new(cfg).unwrap();
    let frame = noisy.render(&mut scene, &pose, &mut Rng::new(1)).unwrap();
    let mut fusion = Fusion::new(FusionConfig::default());
    let out = fusion.add(&view(&frame, &noisy)).unwrap();
    let truth = vantage_perception::Plane {
        normal: [0.0, 0.0, 1.0],
        d: 0.0,
    };
    assert!(out.plane.d.abs() < 0.001, "plane offset {} m", out.plane.d);
    assert!(
        out.plane.angle_to_deg(&truth) < 0.5,
        "plane tilt {} deg",
        out.plane.angle_to_deg(&truth)
    );

    // Without noise: every voxel of the object's surface above the band is kept as object.
    let mut clean = Renderer::new(CameraConfig::default()).unwrap();
    let frame = clean.render(&mut scene, &pose, &mut Rng::new(1)).unwrap();
    let mut fusion = Fusion::new(FusionConfig::default());
    let out = fusion.add(&view(&frame, &clean)).unwrap();
    let world_pts = frame.world_points(&clean.intrinsics());
    let on_object: Vec<&Point3<f32>> = world_pts
        .iter()
        .filter(|p| p.z > 0.0075 + 0.005 && p.x.abs() < 0.04 && p.y.abs() < 0.04)
        .collect();
    assert!(on_object.len() > 5000);
    let size = 0.0075f32;
    let key = |p: &Point3<f32>| {
        (
            (p.x / size).floor() as i32,
            (p.y / size).floor() as i32,
            (p.z / size).floor() as i32,
        )
    };
    let kept: std::collections::HashSet<_> = out.object.iter().map(key).collect();
    let missing = on_object.iter().filter(|p| !kept.contains(&key(p))).count();
    assert_eq!(
        missing, 0,
        "{missing} object points were dropped with the table"
    );
    assert!(out.table.len() > 1000);
    assert!(out.table.iter().all(|p| p.z.abs() < 0.006));
}

#[test]
fn a_lying_prism_seen_from_one_side_has_no_grasp_and_from_both_sides_has_one() {
    let (mut scene, mut renderer, mut fusion) = lying_square_prism();
    let config = GraspConfig::default();
    // First view from the +x side: the top and one long face.
    let guess = Viewsphere::new(Point3::new(0.0, 0.0, 0.03), ViewsphereConfig::default());
    let first = guess.camera_pose(&View {
        theta_rad: 0.0,
        phi_rad: 55f64.to_radians(),
    });
    let frame = renderer
        .render(&mut scene, &first, &mut Rng::new(0))
        .unwrap();
    let out = fusion.add(&view(&frame, &renderer)).unwrap();
    match synthesize(&out, &config) {
        Err(GraspError::NoPairAboveThreshold {
            best_quality_deg, ..
        }) => {
            eprintln!("one side: no pair above threshold (best {best_quality_deg:.1})");
        }
        other => panic!("one side must give no good pair, got {other:?}"),
    }
    // The viewsphere is centred on the first view's centroid; go round to the -x side.
    let sphere = Viewsphere::new(
        out.first_centroid.cast::<f64>(),
        ViewsphereConfig::default(),
    );
    let second = sphere.camera_pose(&View {
        theta_rad: std::f64::consts::PI,
        phi_rad: 55f64.to_radians(),
    });
    let frame = renderer
        .render(&mut scene, &second, &mut Rng::new(0))
        .unwrap();
    let out = fusion.add(&view(&frame, &renderer)).unwrap();
    let grasp =
        synthesize(&out, &config).unwrap_or_else(|e| panic!("both sides must give a grasp: {e}"));
    eprintln!(
        "both sides: quality {:.1}, width {:.1} mm, {} candidates, {} checked",
        grasp.quality_deg,
        grasp.width_m * 1e3,
        grasp.candidates,
        grasp.checked
    );
    assert!(grasp.quality_deg >= 150.0);
    // Across the long faces, 50 mm apart.
    let axis = grasp.pose.rotation * Vector3::x();
    assert!(axis.x.abs() > 0.95, "closing axis {axis:?}");
    assert!((grasp.width_m - 0.05).abs() < 0.01, "{}", grasp.width_m);
    // The unexplored region shrank with the second view.
    assert!(out.frames == 2 && !out.unexplored.is_empty());
}

#[test]
fn a_pair_wider_than_the_gripper_is_never_a_candidate() {
    // Two parallel walls 90 mm apart: perfect antipodal normals, too wide.
    let mut object = Vec::new();
    let mut views = Vec::new();
    for i in 0..15 {
        for j in 0..15 {
            let (y, z) = (i as f32 * 0.005 - 0.035, 0.02 + j as f32 * 0.005);
            object.push(Point3::new(-0.045, y, z));
            views.push(-Vector3::x());
            object.push(Point3::new(0.045, y, z));
            views.push(Vector3::x());
        }
    }
    let fused = vantage_perception::FusionOutput {
        object,
        object_normals: views,
        voxel_size_m: 0.0075,
        table: vec![],
        plane: vantage_perception::Plane {
            normal: [0.0, 0.0, 1.0],
            d: 0.0,
        },
        unexplored: vec![],
        first_centroid: Point3::origin(),
        frames: 1,
    };
    let e = synthesize(&fused, &GraspConfig::default()).unwrap_err();
    assert!(matches!(e, GraspError::NoPairAboveThreshold { .. }), "{e}");
    // 70 mm apart, the same walls give a grasp.
    let mut near = fused.clone();
    for p in near.object.iter_mut() {
        p.x *= 70.0 / 90.0;
    }
    let g = synthesize(&near, &GraspConfig::default()).unwrap();
    assert!(
        (g.width_m - 0.07).abs() < 1e-3 && g.quality_deg > 170.0,
        "{g:?}"
    );
}

#[test]
fn a_5_mm_bowl_wall_seen_from_both_sides_keeps_both_faces_and_is_grasped_across_it() {
    // The test bowl, 160 mm across, 5 mm wall: wider than the gripper, so
    // only its wall can be grasped.
    let mut scene = settled("test_bowl", Isometry3::translation(0.0, 0.0, 0.002));
    let mut renderer = Renderer::new(CameraConfig::default()).unwrap();
    let mut fusion = Fusion::new(FusionConfig::default());
    let sphere = Viewsphere::new(Point3::new(0.0, 0.0, 0.035), ViewsphereConfig::default());
    // From +x the near wall's outside; from -x, high, the same wall's inside.
    let mut out = None;
    for (theta, phi) in [(0.0, 40f64), (std::f64::consts::PI, 60.0)] {
        let pose = sphere.camera_pose(&View {
            theta_rad: theta,
            phi_rad: phi.to_radians(),
        });
        let frame = renderer
            .render(&mut scene, &pose, &mut Rng::new(0))
            .unwrap();
        out = Some(fusion.add(&view(&frame, &renderer)).unwrap());
    }
    let out = out.unwrap();
    // Near the +x rim, points facing out (+x) and in (-x) lie a wall apart.
    let near_rim = |facing: f32| -> Vec<f32> {
        out.object
            .iter()
            .zip(&out.object_normals)
            .filter(|(p, n)| p.y.abs() < 0.01 && p.x > 0.05 && n.x * facing > 0.8)
            .map(|(p, _)| p.x)
            .collect()
    };
    let (outside, inside) = (near_rim(1.0), near_rim(-1.0));
    assert!(
        outside.len() >= 3 && inside.len() >= 3,
        "{outside:?} {inside:?}"
    );
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    assert!(
        mean(&outside) > mean(&inside),
        "the outer face lies outside the inner one: {outside:?} {inside:?}"
    );
    let grasp = synthesize(&out, &GraspConfig::default())
        .unwrap_or_else(|e| panic!("both faces of the wall must give a grasp: {e}"));
    eprintln!(
        "bowl wall: quality {:.1}, width {:.1} mm, contacts {:?}",
        grasp.quality_deg,
        grasp.width_m * 1e3,
        grasp.contacts
    );
    // Across the 5 mm wall (the sheet's normal tilts with the flare).
    assert!(grasp.width_m < 0.01, "{}", grasp.width_m);
    assert!(grasp.quality_deg >= 150.0);
}

#[test]
fn an_unchecked_found_grasp_gets_the_grip_margins_a_plan_would_have() {
    // The lying prism seen from both long sides: plans exist. The first
    // plan's grasp, planned again as if its approach had not been checked,
    // has the same margins; a 100 times denser object the same grasp's
    // margins a hundredth as large (below the hold margin of 1).
    use vantage_perception::grasp::{plan, plan_unchecked, HoldModel};
    let (mut scene, mut renderer, mut fusion) = lying_square_prism();
    let views = [0.0, std::f64::consts::PI].map(|theta_rad| View {
        theta_rad,
        phi_rad: 55f64.to_radians(),
    });
    let out = fuse_views(&mut scene, &mut renderer, &mut fusion, &views);
    let config = GraspConfig::default();
    let model = HoldModel::default();
    let plans = plan(&out, &config, &model).unwrap();
    let best = &plans[0];
    let again = plan_unchecked(&best.grasp, &out, &config, &model);
    assert_eq!(again.lift_margin, best.lift_margin);
    assert_eq!(again.torque_margin, best.torque_margin);
    assert!(best.margin() >= 1.0, "{best:?}");
    let dense = HoldModel {
        density_kg_m3: model.density_kg_m3 * 100.0,
        ..model
    };
    let heavy = plan_unchecked(&best.grasp, &out, &config, &dense);
    assert!((heavy.lift_margin * 100.0 - best.lift_margin).abs() < 1e-3 * best.lift_margin);
    assert!(heavy.margin() < 1.0, "{heavy:?}");
}

#[test]
fn a_lying_cylinder_too_low_for_the_palm_over_it_is_planned_nearer_the_finger_tips() {
    // A lying cylinder 60 mm across, pinched across its diameter: from
    // above with the contacts at the pads' centres the palm meets its top
    // (it is 30 mm over the axis, the palm 20 mm), and level the wrist
    // meets the table (the axis is 30 mm up, the wrist 35 mm in radius).
    use vantage_perception::grasp::{plan, HoldModel};
    use vantage_scene::mesh::Mesh;
    let lying = Isometry3::from_parts(
        Translation3::new(-0.075, 0.0, 0.03),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f32::consts::FRAC_PI_2),
    );
    let mesh = Mesh::cylinder(0.03, 0.15, 48).transformed(&lying);
    let mut scene = Scene::new(Table::default(), mesh).unwrap();
    let mut renderer = Renderer::new(CameraConfig::default()).unwrap();
    let mut fusion = Fusion::new(FusionConfig::default());
    let views = [0.5, 2.0, 3.6, 5.2].map(|theta_rad| View {
        theta_rad,
        phi_rad: 50f64.to_radians(),
    });
    let out = fuse_views(&mut scene, &mut renderer, &mut fusion, &views);
    let config = GraspConfig::default();
    let model = HoldModel::default();
    let depth_of = |p: &vantage_perception::grasp::PlannedGrasp| {
        let g = &p.grasp;
        let mid = nalgebra::center(&g.contacts[0], &g.contacts[1]);
        (g.pose.inverse() * mid).z
    };
    let plans = plan(&out, &config, &model).unwrap();
    let deep = plans
        .iter()
        .filter(|p| (depth_of(p) - model.deeper_m).abs() < 2e-3)
        .count();
    eprintln!(
        "{} plans, {deep} with the contacts {:.0} mm toward the tips",
        plans.len(),
        model.deeper_m * 1e3
    );
    assert!(deep >= 1, "{plans:?}");
    let shallow = HoldModel {
        deeper_m: 0.0,
        ..model
    };
    let at_centres = plan(&out, &config, &shallow).map_or(0, |p| p.len());
    assert!(
        at_centres < plans.len(),
        "{at_centres} against {}",
        plans.len()
    );
}
