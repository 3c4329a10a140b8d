//! The object library of docs/method.md section 10, built procedurally, plus any
//! OBJ/STL mesh by path and scale; and the pose sampler.
//!
//! Object frame: z up when the object stands, origin at the centre of its base.

use crate::mesh::{Mesh, MeshError};
use crate::rng::Rng;
use crate::SceneError;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;
use std::f32::consts::{FRAC_PI_2, TAU};
use std::path::Path;

/// Training or test object (docs/method.md section 10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// For generating labelled data and training the policy.
    Train,
    /// Held out for evaluation; every loaded mesh is a test object.
    Test,
}

/// A convex piece of an object's collision shape, in the object frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Part {
    /// A box.
    Cuboid {
        /// Half extents along the part's axes, metres.
        half: Vector3<f32>,
        /// The box's centre and axes in the object frame.
        pose: Isometry3<f32>,
    },
    /// A cylinder along the part's local z axis, centred on the part origin.
    Cylinder {
        /// Radius, metres.
        radius: f32,
        /// Half the length along the part's z axis, metres.
        half_height: f32,
        /// The cylinder's centre and axes in the object frame.
        pose: Isometry3<f32>,
    },
    /// The convex hull of these points (object frame); loaded meshes use it.
    Hull {
        /// The hull's points, object frame, metres.
        points: Vec<Point3<f32>>,
    },
}

impl Part {
    /// Points whose convex hull is the part (cylinders: 16-gons on both caps).
    pub fn outline(&self) -> Vec<Point3<f32>> {
        match self {
            Part::Cuboid { half, pose } => (0..8)
                .map(|k| {
                    let s = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
                    pose * Point3::new(s(1) * half.x, s(2) * half.y, s(4) * half.z)
                })
                .collect(),
            Part::Cylinder {
                radius,
                half_height,
                pose,
            } => (0..32)
                .map(|k| {
                    let a = (k % 16) as f32 / 16.0 * TAU;
                    let z = if k < 16 { -half_height } else { *half_height };
                    pose * Point3::new(radius * a.cos(), radius * a.sin(), z)
                })
                .collect(),
            Part::Hull { points } => points.clone(),
        }
    }
}

/// A way the object can rest on the table: a rotation of the object frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Rest {
    /// Name of the rest (`standing`, `lying`, `lying-narrow`, `lying-y`).
    pub name: String,
    /// Rotation of the object frame into the resting orientation, before the sampled yaw.
    pub rotation: UnitQuaternion<f32>,
    /// How often a drop ends in it, relative to the other rests (built-in
    /// objects: 1 each, drawn uniformly; meshes: the stable facet's share).
    pub weight: f32,
}

/// An object: the mesh the camera sees, the parts physics uses, how it rests.
#[derive(Debug, Clone)]
pub struct ObjectModel {
    /// The built-in name, or a loaded mesh's file stem.
    pub name: String,
    /// Training or test object.
    pub split: Split,
    /// Human-readable description, with the size in millimetres.
    pub description: String,
    /// The surface the camera sees, object frame.
    pub mesh: Mesh,
    /// Convex pieces of the shape physics collides, object frame.
    pub parts: Vec<Part>,
    /// The ways it can rest on the table; index 0 is standing.
    pub rests: Vec<Rest>,
    /// Total mass, kg.
    pub mass_kg: f32,
}

/// The gripper's largest opening (docs/method.md section 6).
pub const MAX_GRIPPER_WIDTH_M: f32 = 0.08;

fn standing() -> Rest {
    Rest {
        name: "standing".into(),
        rotation: UnitQuaternion::identity(),
        weight: 1.0,
    }
}

fn lying(name: &str, axis: Vector3<f32>) -> Rest {
    Rest {
        name: name.into(),
        rotation: UnitQuaternion::from_scaled_axis(axis * FRAC_PI_2),
        weight: 1.0,
    }
}

fn at(x: f32, y: f32, z: f32) -> Isometry3<f32> {
    Isometry3::translation(x, y, z)
}

/// A box object standing on its base: `w` x `d` footprint, `h` tall.
fn prism(name: &str, split: Split, w: f32, d: f32, h: f32, description: &str) -> ObjectModel {
    let half = Vector3::new(w / 2.0, d / 2.0, h / 2.0);
    let mut rests = vec![standing(), lying("lying", Vector3::x())];
    if (w - d).abs() > 1e-6 {
        rests.push(lying("lying-narrow", Vector3::y()));
    }
    ObjectModel {
        name: name.to_string(),
        split,
        description: format!(
            "{description}, {:.0} x {:.0} x {:.0} mm",
            w * 1e3,
            d * 1e3,
            h * 1e3
        ),
        mesh: Mesh::cuboid(half).transformed(&at(0.0, 0.0, h / 2.0)),
        parts: vec![Part::Cuboid {
            half,
            pose: at(0.0, 0.0, h / 2.0),
        }],
        rests,
        // Painted wood, ~600 kg/m^3.
        mass_kg: 600.0 * w * d * h,
    }
}

/// Wall pieces of a thin shell of revolution from (r0, z0) to (r1, z1).
fn shell_parts(r0: f32, z0: f32, r1: f32, z1: f32, wall: f32, pieces: usize) -> Vec<Part> {
    let rm = (r0 + r1) / 2.0 - wall / 2.0;
    let zm = (z0 + z1) / 2.0;
    let slope = ((r1 - r0) / (z1 - z0)).atan();
    let len = ((r1 - r0).powi(2) + (z1 - z0).powi(2)).sqrt();
    // Each piece spans its share of the circumference at the widest radius, so
    // neighbours overlap instead of leaving gaps.
    let tangential = TAU * r0.max(r1) / pieces as f32 / 2.0 * 1.05;
    (0..pieces)
        .map(|k| {
            let a = k as f32 / pieces as f32 * TAU;
            let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
            // Tilt the piece about its tangential axis to follow the profile.
            let tilt = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), slope);
            let centre = yaw * Vector3::new(rm, 0.0, zm);
            Part::Cuboid {
                half: Vector3::new(wall / 2.0, tangential, len / 2.0),
                pose: Isometry3::from_parts(Translation3::from(centre), yaw * tilt),
            }
        })
        .collect()
}

fn bowl(name: &str, split: Split, diameter: f32, height: f32) -> ObjectModel {
    // A 5 mm wall, as a stoneware or porcelain bowl's. It is thinner than
    // fusion's 7.5 mm voxel: the grid keeps its two faces apart by the side
    // each faces (docs/method.md section 5), where one centroid per voxel
    // merged them into one sheet with no antipodal pair across it.
    let (r, wall) = (diameter / 2.0, 0.005);
    let rb = r * 0.55;
    // Profile: outside from the base up a gently curved wall, the rim, the inside back down.
    let n = 8;
    let mut profile = vec![(0.0, 0.0), (rb, 0.0)];
    for i in 1..=n {
        let s = i as f32 / n as f32;
        // A quarter-ellipse flare from the base to the rim.
        profile.push((rb + (r - rb) * (s * FRAC_PI_2).sin(), height * s));
    }
    let outer: Vec<(f32, f32)> = profile[1..].to_vec();
    for &(pr, pz) in outer.iter().rev() {
        profile.push(((pr - wall).max(0.0), pz.max(wall)));
    }
    profile.push((0.0, wall));
    let mesh = Mesh::revolve(&profile, 48);
    let mut parts = vec![Part::Cylinder {
        radius: rb,
        half_height: wall / 2.0,
        pose: at(0.0, 0.0, wall / 2.0),
    }];
    // The upper half of the wall as one ring of slabs per segment of the
    // profile, so that physics' rim flares as the seen one does: one cone
    // from the base to the rim met the fingers at 27 degrees where the
    // camera saw the rim vertical, and the pads touched it along a line.
    // The lower half stays one cone, as before (rings there set the bowl
    // spinning on the table).
    let half = outer.len() / 2;
    parts.extend(shell_parts(rb, 0.0, outer[half].0, outer[half].1, wall, 20));
    for pair in outer[half..].windows(2) {
        let ((r0, z0), (r1, z1)) = (pair[0], pair[1]);
        parts.extend(shell_parts(r0, z0, r1, z1, wall, 20));
    }
    ObjectModel {
        name: name.to_string(),
        split,
        description: format!(
            "bowl, {:.0} mm across the rim, {:.0} mm tall, {:.0} mm wall",
            diameter * 1e3,
            height * 1e3,
            wall * 1e3
        ),
        // A stoneware bowl of this size weighs about 0.4 kg (its 5 mm wall at
        // stoneware's 2400 kg/m^3 would make it about 0.36 kg).
        mass_kg: 0.40 * (diameter / 0.16).powi(2),
        mesh,
        parts,
        rests: vec![standing()],
    }
}

fn glass(name: &str, split: Split, diameter: f32, height: f32) -> ObjectModel {
    let (r, wall, base) = (diameter / 2.0, 0.003, 0.008);
    let mesh = Mesh::revolve(
        &[
            (0.0, 0.0),
            (r, 0.0),
            (r, height),
            (r - wall, height),
            (r - wall, base),
            (0.0, base),
        ],
        48,
    );
    // The base sits inside the wall: a full-radius disc would let a lying
    // glass roll on its smooth rim instead of resting on the wall's facets.
    let mut parts = vec![Part::Cylinder {
        radius: r - wall,
        half_height: base / 2.0,
        pose: at(0.0, 0.0, base / 2.0),
    }];
    // Physics gets the same 3 mm wall, as 24 slabs (8 mm slabs were needed
    // while rapier recycled contacts over 5 cm of drift: see World::new).
    parts.extend(shell_parts(r, 0.0, r, height, 0.003, 24));
    ObjectModel {
        name: name.to_string(),
        split,
        description: format!(
            "glass, hollow with an open top, {:.0} mm across, {:.0} mm tall, 3 mm wall",
            diameter * 1e3,
            height * 1e3
        ),
        mass_kg: 2500.0 * mesh.volume() as f32,
        mesh,
        parts,
        // Standing or lying, as the method's other objects (lying, the wall
        // compound rocked for ever while rapier recycled stale contacts).
        rests: vec![standing(), lying("lying", Vector3::x())],
    }
}

/// A cordless drill: battery base, handle, motor body and chuck pointing +x.
fn drill() -> ObjectModel {
    let pieces: [(Vector3<f32>, Point3<f32>); 2] = [
        // Battery pack the drill stands on.
        (
            Vector3::new(0.040, 0.045, 0.015),
            Point3::new(0.0, 0.0, 0.015),
        ),
        // Handle.
        (
            Vector3::new(0.018, 0.022, 0.060),
            Point3::new(0.0, 0.0, 0.090),
        ),
    ];
    let mut mesh = Mesh::default();
    let mut parts = Vec::new();
    for (half, c) in pieces {
        mesh.append(&Mesh::cuboid(half).transformed(&at(c.x, c.y, c.z)));
        parts.push(Part::Cuboid {
            half,
            pose: at(c.x, c.y, c.z),
        });
    }
    // Motor body and chuck: cylinders along +x.
    let along_x = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), FRAC_PI_2);
    for (radius, x0, len) in [(0.030f32, -0.050f32, 0.170f32), (0.016, 0.120, 0.050)] {
        let pose = Isometry3::from_parts(Translation3::new(x0, 0.0, 0.180), along_x);
        mesh.append(&Mesh::cylinder(radius, len, 32).transformed(&pose));
        parts.push(Part::Cylinder {
            radius,
            half_height: len / 2.0,
            pose: Isometry3::from_parts(Translation3::new(x0 + len / 2.0, 0.0, 0.180), along_x),
        });
    }
    ObjectModel {
        name: "drill".to_string(),
        split: Split::Test,
        description: "cordless drill: 80 x 90 mm battery base, 36 x 44 x 120 mm handle, 60 mm motor body, 32 mm chuck; 220 mm long, 210 mm tall".to_string(),
        mesh,
        parts,
        rests: vec![standing(), lying("lying", Vector3::x())],
        // The YCB power drill (Calli et al. 2015): 895 g.
        mass_kg: 0.895,
    }
}

/// Every built-in object; its index is its `object_id` in commands.
pub fn library() -> Vec<ObjectModel> {
    vec![
        prism(
            "square_prism",
            Split::Train,
            0.05,
            0.05,
            0.15,
            "square prism",
        ),
        bowl("bowl", Split::Train, 0.14, 0.06),
        prism(
            "test_square_prism",
            Split::Test,
            0.06,
            0.06,
            0.12,
            "square prism",
        ),
        bowl("test_bowl", Split::Test, 0.16, 0.07),
        prism(
            "rectangular_prism",
            Split::Test,
            0.04,
            0.07,
            0.16,
            "rectangular prism",
        ),
        drill(),
        glass("glass", Split::Test, 0.075, 0.12),
    ]
}

/// An object named on the command line: a built-in name, or a mesh path with
/// an optional scale (`mug.obj@0.05`; default 1.0).
pub fn resolve(spec: &str) -> Result<ObjectModel, SceneError> {
    let lib = library();
    if let Some(obj) = lib.iter().find(|o| o.name == spec) {
        return Ok(obj.clone());
    }
    let (path, scale) = match split_scale(spec) {
        Some((p, s)) => (
            p,
            s.parse::<f32>().map_err(|_| SceneError::BadScale {
                spec: spec.to_string(),
                scale: s.to_string(),
            })?,
        ),
        None => (spec, 1.0),
    };
    let looks_like_file = path.contains('/') || path.contains('.');
    if !looks_like_file {
        let names: Vec<&str> = lib.iter().map(|o| o.name.as_str()).collect();
        return Err(SceneError::UnknownObject {
            spec: spec.to_string(),
            known: names.join(", "),
        });
    }
    Ok(from_mesh(Path::new(path), scale)?)
}

/// A mesh spec's path and the scale after its last `@`, if it has one.
/// An `@` in a folder's name (`/tmp/a@b/mug.obj`) or in a file that exists
/// as named (`mug@2x.obj`) is part of the path, not a scale.
fn split_scale(spec: &str) -> Option<(&str, &str)> {
    if Path::new(spec).is_file() {
        return None;
    }
    spec.rsplit_once('@')
        .filter(|(_, scale)| !scale.contains(['/', std::path::MAIN_SEPARATOR]))
}

/// Objects named on the command line, each by [`resolve`], with distinct
/// names: a mesh whose file name is already taken (by a built-in object or
/// an earlier mesh) is named by its path as given, so results never merge
/// two objects.
pub fn resolve_all(specs: &[String]) -> Result<Vec<ObjectModel>, SceneError> {
    let builtin: Vec<String> = library().into_iter().map(|o| o.name).collect();
    let mut out: Vec<ObjectModel> = Vec::new();
    for spec in specs.iter().map(|s| s.trim()) {
        let mut object = resolve(spec)?;
        let is_mesh = !builtin.contains(&spec.to_string());
        let taken = |name: &str, out: &[ObjectModel]| {
            (is_mesh && builtin.iter().any(|b| b == name)) || out.iter().any(|o| o.name == name)
        };
        if taken(&object.name, &out) {
            let path = split_scale(spec).map_or(spec, |(p, _)| p).to_string();
            object.name = path;
            let mut k = 2;
            while taken(&object.name, &out) {
                object.name = format!("{spec}#{k}");
                k += 1;
            }
        }
        out.push(object);
    }
    Ok(out)
}

/// The thinnest mesh physics can take, metres: a 2 mm needle tunnelled
/// through the table at 40 m/s.
const MIN_THICKNESS_M: f32 = 0.004;

/// The thinnest rod physics can take, metres (its second-smallest extent):
/// bars 200 mm long and 5 or 6 mm across fell through the table in 2 of 6
/// drops each, 7 and 8 mm ones in none (plates 5 mm thin settle).
const MIN_ROD_M: f32 = 0.008;

/// Density assumed for a loaded mesh, kg/m^3 (plastic, wood: 500 to 1200;
/// the lower end, since a mesh's convex parts over-fill its hollows).
const MESH_DENSITY_KG_M3: f32 = 500.0;

/// An object from a mesh file. Physics and the reach check use a compound of
/// convex parts from parry's approximate convex decomposition (V-HACD), so
/// a mug keeps its hollow, wall and handle; the rests are the stable facets
/// of its convex hull with their probabilities ([`crate::rests`]); the
/// camera sees the mesh itself, watertight or not.
pub fn from_mesh(path: &Path, scale: f32) -> Result<ObjectModel, MeshError> {
    let mut mesh = Mesh::load(path, scale)?;
    let err = |message: String| MeshError {
        source: path.display().to_string(),
        message,
    };
    // Put the origin at the centre of the base, like the built-ins.
    let (lo, hi) = mesh.aabb().ok_or_else(|| err("the mesh is empty".into()))?;
    let shift = Vector3::new(-(lo.x + hi.x) / 2.0, -(lo.y + hi.y) / 2.0, -lo.z);
    for p in &mut mesh.vertices {
        p.coords += shift;
    }
    let parts = if is_convex(&mesh) {
        vec![Part::Hull {
            points: hull_points(&mesh.vertices),
        }]
    } else {
        convex_parts(&mesh)
    };
    let (volume, centre) = parts_volume(&parts);
    if volume.is_nan() || volume <= 0.0 {
        return Err(err(
            "its convex parts enclose no volume (a flat or empty mesh)".into(),
        ));
    }
    let (hull_v, hull_t) = crate::rests::hull(&mesh.vertices)
        .ok_or_else(|| err("the mesh has no convex hull (it is flat)".into()))?;
    // Rests a drop ends in less than one time in a hundred are not drawn.
    let rests: Vec<Rest> = crate::rests::stable_rests(&hull_v, &hull_t, &centre, 0.01)
        .into_iter()
        .enumerate()
        .map(|(k, r)| Rest {
            name: format!("rest-{} ({:.0}%)", k + 1, r.probability * 100.0),
            rotation: r.rotation,
            weight: r.probability,
        })
        .collect();
    if rests.is_empty() {
        return Err(err("no facet of its hull is a stable rest".into()));
    }
    let e = mesh.extents();
    let mut sides = [e.x, e.y, e.z];
    sides.sort_by(f32::total_cmp);
    if sides[0] < MIN_THICKNESS_M {
        return Err(err(format!(
            "it is {:.1} mm thin; thinner than {:.0} mm is beyond the simulation's contacts (check the scale)",
            sides[0] * 1e3,
            MIN_THICKNESS_M * 1e3
        )));
    }
    if sides[1] < MIN_ROD_M {
        return Err(err(format!(
            "it is a rod {:.1} x {:.1} mm across; one thinner than {:.0} mm falls through the simulated table (check the scale)",
            sides[0] * 1e3,
            sides[1] * 1e3,
            MIN_ROD_M * 1e3
        )));
    }
    Ok(ObjectModel {
        name: path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("mesh")
            .to_string(),
        split: Split::Test,
        description: format!(
            "mesh {} at scale {scale}, {:.0} x {:.0} x {:.0} mm, {} convex parts, {} stable rests",
            path.display(),
            e.x * 1e3,
            e.y * 1e3,
            e.z * 1e3,
            parts.len(),
            rests.len()
        ),
        mass_kg: (MESH_DENSITY_KG_M3 * volume).clamp(0.02, 2.0),
        parts,
        rests,
        mesh,
    })
}

/// Whether a closed mesh encloses its hull's volume (within 2%): then it
/// is its own convex part and decomposition would only split it.
fn is_convex(mesh: &Mesh) -> bool {
    let Some((v, t)) = crate::rests::hull(&mesh.vertices) else {
        return false;
    };
    let hull = Mesh {
        vertices: v,
        triangles: t.into_iter().map(|t| t.map(|i| i as u32)).collect(),
    };
    let (closed, whole) = (mesh.volume(), hull.volume().abs());
    mesh.validate("").is_ok() && whole > 0.0 && (closed - whole).abs() < 0.02 * whole
}

/// The mesh as convex parts: V-HACD at parry's defaults (64 voxels across),
/// its exact hulls; a mesh it cannot split stays one hull.
fn convex_parts(mesh: &Mesh) -> Vec<Part> {
    let points: Vec<parry3d::math::Vector> = mesh
        .vertices
        .iter()
        .map(crate::convert::point_to_glam)
        .collect();
    let indices: Vec<[u32; 3]> = mesh.triangles.clone();
    let params = parry3d::transformation::vhacd::VHACDParameters::default();
    let decomposition =
        parry3d::transformation::vhacd::VHACD::decompose(&params, &points, &indices, true);
    let parts: Vec<Part> = decomposition
        .compute_exact_convex_hulls(&points, &indices)
        .into_iter()
        .filter(|(_, t)| t.len() >= 4)
        .map(|(v, _)| {
            let v: Vec<Point3<f32>> = v.into_iter().map(crate::convert::point_from_glam).collect();
            Part::Hull {
                points: hull_points(&v),
            }
        })
        // A sliver part (nearly flat) gives parry a polyhedron without
        // faces, which panicked in the first physics step.
        .filter(|part| parts_volume(std::slice::from_ref(part)).0 > 1e-9)
        .collect();
    if parts.is_empty() {
        vec![Part::Hull {
            points: hull_points(&mesh.vertices),
        }]
    } else {
        parts
    }
}

/// Points a convex part keeps at most: parry's polyhedron of a denser one
/// (a 10,000-sided cylinder's 20,000 vertices) failed to build.
const MAX_HULL_POINTS: usize = 4096;

/// A convex part's points, thinned when there are more than
/// [`MAX_HULL_POINTS`]: one point per cell of a grid from 0.5 mm, doubled
/// until few enough are left (the hull moves by at most a cell).
fn hull_points(points: &[Point3<f32>]) -> Vec<Point3<f32>> {
    let mut cell = 0.0005f32;
    let mut kept = points.to_vec();
    while kept.len() > MAX_HULL_POINTS {
        let mut seen = std::collections::HashSet::new();
        kept = points
            .iter()
            .filter(|p| seen.insert(p.coords.map(|c| (c / cell).floor() as i64)))
            .copied()
            .collect();
        cell *= 2.0;
    }
    kept
}

/// Total volume and centre of mass of convex parts (solid, uniform density).
fn parts_volume(parts: &[Part]) -> (f32, Point3<f32>) {
    let (mut volume, mut moment) = (0.0f64, Vector3::<f64>::zeros());
    for part in parts {
        let Some((v, t)) = crate::rests::hull(&part.outline()) else {
            continue;
        };
        let origin = v[0].coords.cast::<f64>();
        for tri in t {
            let [a, b, c] = tri.map(|i| v[i].coords.cast::<f64>() - origin);
            let vol = a.dot(&b.cross(&c)) / 6.0;
            volume += vol;
            moment += (a + b + c) / 4.0 * vol + origin * vol;
        }
    }
    if volume.abs() < 1e-15 {
        return (0.0, Point3::origin());
    }
    (volume as f32, Point3::from((moment / volume).cast::<f32>()))
}

/// One of `allowed` rests by weight; uniform (one draw below the count, as
/// it always was for the built-in objects) when the weights are equal.
fn draw_weighted(allowed: &[usize], object: &ObjectModel, rng: &mut Rng) -> usize {
    let w: Vec<f32> = allowed.iter().map(|&r| object.rests[r].weight).collect();
    if w.iter().all(|x| (x - w[0]).abs() < 1e-9) {
        return allowed[rng.below(allowed.len())];
    }
    let total: f32 = w.iter().sum();
    let mut u = rng.range(0.0, total as f64) as f32;
    for (k, x) in w.iter().enumerate() {
        if u < *x {
            return allowed[k];
        }
        u -= x;
    }
    allowed[allowed.len() - 1]
}

/// A sampled pose on the table.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectPose {
    /// Index of the rest in `ObjectModel::rests`.
    pub rest: usize,
    /// The rest's name.
    pub rest_name: String,
    /// Rotation about world z applied after the rest, radians in [0, 2 pi).
    pub yaw_rad: f32,
    /// Object frame into world frame, the lowest point on z = `drop_height_m`.
    pub iso: Isometry3<f32>,
}

/// The pose sampler's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSampler {
    /// Uniform offset of the object from the table centre, metres.
    pub max_offset_m: f32,
    /// Height of the lowest point above the table when the object is dropped.
    pub drop_height_m: f32,
    /// The gripper's opening, metres (default 80 mm): rests it cannot grasp in principle are
    /// not sampled.
    pub gripper_width_m: f32,
}

impl Default for PoseSampler {
    fn default() -> Self {
        Self {
            max_offset_m: 0.02,
            drop_height_m: 0.002,
            gripper_width_m: MAX_GRIPPER_WIDTH_M,
        }
    }
}

impl ObjectModel {
    /// Can a parallel gripper of `width` grasp the object in this rest at all?
    /// It closes horizontally, so some convex part of the object (the whole
    /// prism, the drill's handle, a bowl's wall) must have a horizontal width
    /// that fits between the fingers.
    pub fn graspable_in_principle(&self, rest: usize, width: f32) -> bool {
        self.narrowest_part_width(rest) <= width
    }

    /// The least horizontal width of any convex part in rest `rest`, over
    /// every yaw (1 degree steps): the sampler draws the yaw, so the one a
    /// rest's rotation happens to carry (an octagonal rod's 22.5 degrees) is
    /// no constraint.
    pub fn narrowest_part_width(&self, rest: usize) -> f32 {
        let rotation = self.rests[rest].rotation;
        let across = |xy: &[(f32, f32)], deg: u32| {
            let (s, c) = (deg as f32).to_radians().sin_cos();
            let (lo, hi) = xy.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &(x, y)| {
                let d = x * c + y * s;
                (lo.min(d), hi.max(d))
            });
            hi - lo
        };
        self.parts
            .iter()
            .map(|part| {
                let xy: Vec<(f32, f32)> = part
                    .outline()
                    .iter()
                    .map(|p| {
                        let q = rotation * p;
                        (q.x, q.y)
                    })
                    .collect();
                (0..180)
                    .map(|deg| across(&xy, deg))
                    .fold(f32::MAX, f32::min)
            })
            .fold(f32::MAX, f32::min)
    }
}

impl PoseSampler {
    /// Samples a rest (standing or lying), a uniform yaw and an offset,
    /// rejecting rests that the gripper cannot grasp in principle.
    pub fn sample(&self, object: &ObjectModel, rng: &mut Rng) -> Result<ObjectPose, SceneError> {
        let allowed: Vec<usize> = (0..object.rests.len())
            .filter(|&r| object.graspable_in_principle(r, self.gripper_width_m))
            .collect();
        if allowed.is_empty() {
            let narrowest = (0..object.rests.len())
                .map(|r| object.narrowest_part_width(r))
                .fold(f32::MAX, f32::min);
            return Err(SceneError::Ungraspable {
                object: object.name.clone(),
                gripper_mm: self.gripper_width_m as f64 * 1e3,
                narrowest_mm: narrowest as f64 * 1e3,
            });
        }
        let rest = draw_weighted(&allowed, object, rng);
        let yaw = rng.range(0.0, std::f64::consts::TAU) as f32;
        let r = rng.range(0.0, 1.0).sqrt() as f32 * self.max_offset_m;
        let a = rng.range(0.0, std::f64::consts::TAU) as f32;
        let rotation =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * object.rests[rest].rotation;
        let rotated = object
            .mesh
            .transformed(&Isometry3::from_parts(Translation3::identity(), rotation));
        let (lo, hi) = rotated.aabb().ok_or_else(|| MeshError {
            source: object.name.clone(),
            message: "the mesh is empty".into(),
        })?;
        // Centre the footprint on the sampled offset and lift the lowest point.
        let t = Vector3::new(
            r * a.cos() - (lo.x + hi.x) / 2.0,
            r * a.sin() - (lo.y + hi.y) / 2.0,
            self.drop_height_m - lo.z,
        );
        Ok(ObjectPose {
            rest,
            rest_name: object.rests[rest].name.clone(),
            yaw_rad: yaw,
            iso: Isometry3::from_parts(Translation3::from(t), rotation),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scale_follows_the_last_at_of_the_file_name_only() {
        assert_eq!(split_scale("mug.obj@0.05"), Some(("mug.obj", "0.05")));
        assert_eq!(split_scale("/tmp/a@b/mug.obj"), None);
        assert_eq!(
            split_scale("/tmp/a@b/mug.obj@2"),
            Some(("/tmp/a@b/mug.obj", "2"))
        );
        // A file that exists as named keeps its `@`.
        let dir = std::env::temp_dir().join(format!("vantage-at-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("mug@2x.obj");
        std::fs::write(&file, "").unwrap();
        assert_eq!(split_scale(file.to_str().unwrap()), None);
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn library_meshes_are_valid_closed_and_sized() {
        for o in library() {
            o.mesh.validate(&o.name).unwrap();
            assert!(o.mesh.volume() > 0.0, "{} is not outward-oriented", o.name);
            assert!(
                o.mesh.triangles.len() <= 4000,
                "{}: {} triangles",
                o.name,
                o.mesh.triangles.len()
            );
            assert!(!o.parts.is_empty() && !o.rests.is_empty());
            let (lo, _) = o.mesh.aabb().unwrap();
            assert!(lo.z.abs() < 1e-6, "{} has its base at z = {}", o.name, lo.z);
        }
        let names: Vec<String> = library().into_iter().map(|o| o.name).collect();
        assert_eq!(names.len(), 7);
    }

    #[test]
    fn sampler_rests_on_the_table_and_rejects_ungraspable_rests() {
        let s = PoseSampler::default();
        let mut rng = Rng::new(3);
        for o in library() {
            for _ in 0..20 {
                let p = s.sample(&o, &mut rng).unwrap();
                let placed = o.mesh.transformed(&p.iso);
                let (lo, _) = placed.aabb().unwrap();
                assert!((lo.z - s.drop_height_m).abs() < 1e-5);
            }
        }
        // A 100 x 100 x 50 mm slab: standing its widths are 100 and 100 (too
        // wide); lying on a side, 50 x 100 fits. The sampler never stands it up.
        let slab = prism("slab", Split::Test, 0.1, 0.1, 0.05, "slab");
        assert!(!slab.graspable_in_principle(0, 0.08));
        assert!(slab.graspable_in_principle(1, 0.08));
        for _ in 0..50 {
            assert_ne!(s.sample(&slab, &mut rng).unwrap().rest_name, "standing");
        }
        // A 100 mm cube fits no rest: a clear error.
        let cube = prism("cube", Split::Test, 0.1, 0.1, 0.1, "cube");
        let e = s.sample(&cube, &mut rng).unwrap_err().to_string();
        assert!(
            e.contains("cannot be grasped by an 80 mm gripper in any rest (its narrowest convex part is 100 mm across"),
            "{e}"
        );
        // A slab turned 45 degrees in its rest is as narrow as it was: the
        // sampler draws the yaw (along x and y it is 58 and 104 mm across).
        let mut turned = prism("turned", Split::Test, 0.03, 0.1, 0.05, "turned");
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3);
        turned.rests[0].rotation = yaw * turned.rests[0].rotation;
        assert!((turned.narrowest_part_width(0) - 0.03).abs() < 1e-3);
        // A hollow bowl wider than the gripper is graspable at its rim.
        let b = bowl("b", Split::Test, 0.2, 0.07);
        assert!(b.graspable_in_principle(0, 0.08));
    }

    #[test]
    fn a_dense_hull_is_thinned_to_what_parry_can_build() {
        // Two rings of 10,000 points, 30 mm across: a 10,000-sided cylinder.
        let ring = |z: f32| {
            (0..10_000).map(move |k| {
                let a = k as f32 / 10_000.0 * std::f32::consts::TAU;
                Point3::new(0.03 * a.cos(), 0.03 * a.sin(), z)
            })
        };
        let dense: Vec<Point3<f32>> = ring(0.0).chain(ring(0.1)).collect();
        let thin = hull_points(&dense);
        assert!(
            thin.len() <= MAX_HULL_POINTS && thin.len() > 500,
            "{}",
            thin.len()
        );
        let glam: Vec<_> = thin.iter().map(crate::convert::point_to_glam).collect();
        assert!(parry3d::shape::SharedShape::convex_hull(&glam).is_some());
        let few = &dense[..100];
        assert_eq!(
            hull_points(few),
            few.to_vec(),
            "a sparse part is kept whole"
        );
    }

    #[test]
    fn resolve_names_and_meshes() {
        assert_eq!(resolve("drill").unwrap().name, "drill");
        let e = resolve("dril").unwrap_err().to_string();
        assert!(
            e.contains("unknown object `dril`") && e.contains("drill"),
            "{e}"
        );
        let d = std::env::temp_dir().join(format!("vantage-obj-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let path = d.join("tri.obj");
        std::fs::write(
            &path,
            "v 0 0 0\nv 100 0 0\nv 0 100 0\nv 0 0 100\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
        )
        .unwrap();
        let o = resolve(&format!("{}@0.001", path.display())).unwrap();
        assert!((o.mesh.extents().x - 0.1).abs() < 1e-6);
        let e = resolve(&format!("{}@big", path.display()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("scale `big` is not a number"), "{e}");
        // A 5 x 100 x 100 mm plate loads; a 5 x 5 x 100 mm rod would fall
        // through the table.
        let faces = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
        std::fs::write(
            d.join("plate.obj"),
            format!("v 0 0 0\nv 5 0 0\nv 0 100 0\nv 0 0 100\n{faces}"),
        )
        .unwrap();
        std::fs::write(
            d.join("rod.obj"),
            format!("v 0 0 0\nv 5 0 0\nv 0 5 0\nv 0 0 100\n{faces}"),
        )
        .unwrap();
        assert!(resolve(&format!("{}@0.001", d.join("plate.obj").display())).is_ok());
        let e = resolve(&format!("{}@0.001", d.join("rod.obj").display()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("it is a rod 5.0 x 5.0 mm across"), "{e}");
        // A mesh named like a built-in object, twice: three distinct names.
        let drill = d.join("drill.obj");
        std::fs::copy(&path, &drill).unwrap();
        let mesh = format!("{}@0.001", drill.display());
        let specs = ["drill".to_string(), mesh.clone(), mesh];
        let names: Vec<String> = resolve_all(&specs)
            .unwrap()
            .into_iter()
            .map(|o| o.name)
            .collect();
        assert_eq!(names[0], "drill");
        assert_eq!(names[1], drill.display().to_string());
        assert_eq!(names[2], format!("{}@0.001#2", drill.display()));
        std::fs::remove_dir_all(d).ok();
    }
}
