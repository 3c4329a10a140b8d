use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use vantage_motion::{MotionConfig, World};
use vantage_world::camera::Table;
use vantage_world::objects::library;

#[test]
fn explore_grasp() {
    let mut w = World::new(MotionConfig::default(), Table::default()).unwrap();
    let lib = library();
    let obj = lib.iter().find(|o| o.name == "test_square_prism").unwrap();
    let settled = w
        .spawn_object(obj, &Isometry3::translation(0.0, 0.0, 0.002))
        .unwrap();
    eprintln!("settled at {:?}", settled.translation.vector);
    for yaw in [0.0f64, 0.5] {
        let snap = w.snapshot().unwrap();
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        let g = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.103), rot);
        let t = std::time::Instant::now();
        let out = w.execute_grasp(&g);
        eprintln!(
            "yaw {yaw}: {out:?} in {:?}, fingers {:?}",
            t.elapsed(),
            w.fingers()
        );
        w.restore(&snap).unwrap();
    }
}

#[test]
fn explore_poor() {
    let mut w = World::new(MotionConfig::default(), Table::default()).unwrap();
    let lib = library();
    let obj = lib.iter().find(|o| o.name == "glass").unwrap();
    let pose = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(0.0f32, 0.06, 0.0375 + 0.002),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f32::consts::FRAC_PI_2),
    );
    let settled = w.spawn_object(obj, &pose).unwrap();
    eprintln!("settled at {:?}", settled.translation.vector);
    for h in [0.0, 0.015, 0.025, 0.03] {
        let snap = w.snapshot().unwrap();
        let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        let g = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.0375 + h), rot);
        let out = w.execute_grasp(&g);
        eprintln!("h {h}: {out:?} fingers {:?}", w.fingers());
        w.restore(&snap).unwrap();
    }
}
