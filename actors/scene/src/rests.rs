//! Stable rest poses of a rigid object on a plane, from its convex hull, with
//! their quasi-static probabilities (the method of trimesh's
//! `compute_stable_poses`, after Goldberg et al. 1999, "Part pose statistics"):
//! dropped in a uniformly random orientation, the object first touches the
//! table on the hull facet its centre of mass "sees" in the direction of
//! gravity, so a facet's probability is the solid angle it subtends from the
//! centre of mass over 4 pi. A facet the centre of mass does not project
//! into is unstable: the object tips over the facet's edge nearest that
//! projection onto the neighbouring facet, and hands its probability on.

use nalgebra::{Point3, UnitQuaternion, Vector3};
use std::collections::HashMap;

/// One stable way to rest.
#[derive(Debug, Clone, PartialEq)]
pub struct StableRest {
    /// Rotation of the object frame that puts the facet down (its outward normal along -z).
    pub rotation: UnitQuaternion<f32>,
    /// Share of random drops that end in this rest, 0 to 1.
    pub probability: f32,
    /// The facet's outward normal, object frame.
    pub normal: Vector3<f32>,
    /// Height of the centre of mass over the facet, metres.
    pub height_m: f32,
}

/// A hull facet: coplanar triangles merged.
struct Facet {
    normal: Vector3<f32>,
    triangles: Vec<[usize; 3]>,
}

/// Facets of the hull (`vertices`, `triangles`), coplanar neighbours
/// (normals within 1 degree) merged.
fn facets(vertices: &[Point3<f32>], triangles: &[[usize; 3]]) -> (Vec<Facet>, Vec<usize>) {
    let normal = |t: &[usize; 3]| {
        let [a, b, c] = t.map(|i| vertices[i]);
        (b - a)
            .cross(&(c - a))
            .try_normalize(1e-12)
            .unwrap_or(Vector3::z())
    };
    let normals: Vec<Vector3<f32>> = triangles.iter().map(normal).collect();
    let mut by_edge: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (k, t) in triangles.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(k);
        }
    }
    // Union-find over edge neighbours with nearly equal normals.
    let mut parent: Vec<usize> = (0..triangles.len()).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let cos_1deg = 1f32.to_radians().cos();
    for pair in by_edge.values() {
        if let [a, b] = pair[..] {
            if normals[a].dot(&normals[b]) > cos_1deg {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                parent[ra] = rb;
            }
        }
    }
    let mut index: HashMap<usize, usize> = HashMap::new();
    let mut out: Vec<Facet> = Vec::new();
    let mut facet_of = vec![0; triangles.len()];
    for k in 0..triangles.len() {
        let r = root(&mut parent, k);
        let f = *index.entry(r).or_insert_with(|| {
            out.push(Facet {
                normal: Vector3::zeros(),
                triangles: Vec::new(),
            });
            out.len() - 1
        });
        out[f].triangles.push(triangles[k]);
        facet_of[k] = f;
    }
    for f in &mut out {
        // Area-weighted mean normal.
        let sum: Vector3<f32> = f
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i]);
                (b - a).cross(&(c - a))
            })
            .sum();
        f.normal = sum.try_normalize(1e-12).unwrap_or(Vector3::z());
    }
    (out, facet_of)
}

/// Solid angle of triangle (a, b, c) seen from `o` (Van Oosterom and Strackee).
fn solid_angle(o: &Point3<f32>, [a, b, c]: [Point3<f32>; 3]) -> f32 {
    let (a, b, c) = (a - o, b - o, c - o);
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let numerator = a.dot(&b.cross(&c));
    let denominator = la * lb * lc + a.dot(&b) * lc + a.dot(&c) * lb + b.dot(&c) * la;
    (2.0 * numerator.atan2(denominator)).abs()
}

/// Where `p` lies past the edges of the facet's triangles: 0 when inside
/// one of them, else the (edge, distance) it is furthest beyond.
fn outside(
    vertices: &[Point3<f32>],
    facet: &Facet,
    p: &Point3<f32>,
) -> Option<((usize, usize), f32)> {
    let mut worst: Option<((usize, usize), f32)> = None;
    for t in &facet.triangles {
        let mut furthest: Option<((usize, usize), f32)> = None;
        for e in 0..3 {
            let (i, j) = (t[e], t[(e + 1) % 3]);
            let (a, b) = (vertices[i], vertices[j]);
            // Inward direction of the edge within the facet's plane.
            let inward = facet.normal.cross(&(b - a)).normalize();
            let beyond = -(p - a).dot(&inward);
            if beyond > 1e-6 && furthest.is_none_or(|(_, d)| beyond > d) {
                furthest = Some(((i.min(j), i.max(j)), beyond));
            }
        }
        match furthest {
            None => return None,
            Some(f) => {
                if worst.is_none_or(|(_, d)| f.1 < d) {
                    worst = Some(f);
                }
            }
        }
    }
    worst
}

/// A convex hull: its vertices and its outward triangles.
pub type Hull = (Vec<Point3<f32>>, Vec<[usize; 3]>);

/// The convex hull of `points`, or `None` when they span no volume.
pub fn hull(points: &[Point3<f32>]) -> Option<Hull> {
    let glam: Vec<parry3d::math::Vector> =
        points.iter().map(crate::convert::point_to_glam).collect();
    let (v, t) = parry3d::transformation::try_convex_hull(&glam).ok()?;
    if t.len() < 4 {
        return None;
    }
    let v = v.into_iter().map(crate::convert::point_from_glam).collect();
    Some((v, t.into_iter().map(|t| t.map(|i| i as usize)).collect()))
}

/// The stable rests of a body whose hull is (`vertices`, `triangles`) and
/// whose centre of mass is `centre`, most probable first; rests below
/// `min_probability` are dropped and the rest renormalised. Empty when the
/// hull is degenerate.
pub fn stable_rests(
    vertices: &[Point3<f32>],
    triangles: &[[usize; 3]],
    centre: &Point3<f32>,
    min_probability: f32,
) -> Vec<StableRest> {
    let (facets, facet_of) = facets(vertices, triangles);
    let mut by_edge: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (k, t) in triangles.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            by_edge
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push(facet_of[k]);
        }
    }
    let probability: Vec<f32> = facets
        .iter()
        .map(|f| {
            f.triangles
                .iter()
                .map(|t| solid_angle(centre, t.map(|i| vertices[i])))
                .sum::<f32>()
                / (4.0 * std::f32::consts::PI)
        })
        .collect();
    // Where each facet ends up: itself if stable, else the neighbour it tips onto.
    let project = |f: &Facet| {
        let v0 = vertices[f.triangles[0][0]];
        centre - f.normal * (centre - v0).dot(&f.normal)
    };
    let next: Vec<Option<usize>> = facets
        .iter()
        .enumerate()
        .map(|(k, f)| {
            outside(vertices, f, &project(f)).and_then(|(edge, _)| {
                by_edge
                    .get(&edge)
                    .and_then(|fs| fs.iter().copied().find(|&g| g != k))
            })
        })
        .collect();
    let mut total: HashMap<usize, f32> = HashMap::new();
    for (k, p) in probability.iter().enumerate() {
        let mut at = k;
        // Tipping lowers the centre of mass, so the walk ends; the bound
        // guards against a degenerate hull.
        for _ in 0..facets.len() {
            match next[at] {
                Some(n) if n != at => at = n,
                _ => break,
            }
        }
        if next[at].is_none() {
            *total.entry(at).or_insert(0.0) += p;
        }
    }
    let mut all: Vec<(usize, f32)> = total.into_iter().collect();
    all.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let mut kept: Vec<(usize, f32)> = all
        .iter()
        .copied()
        .filter(|&(_, p)| p >= min_probability)
        .collect();
    // A round body (a sphere's hundreds of facets) has no rest above the
    // cut: keep its most probable ones instead of none.
    if kept.is_empty() {
        kept = all.into_iter().take(8).collect();
    }
    let sum: f32 = kept.iter().map(|(_, p)| p).sum();
    let mut rests: Vec<StableRest> = kept
        .into_iter()
        .map(|(f, p)| {
            let n = facets[f].normal;
            let v0 = vertices[facets[f].triangles[0][0]];
            StableRest {
                rotation: UnitQuaternion::rotation_between(&n, &-Vector3::z()).unwrap_or_else(
                    || UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f32::consts::PI),
                ),
                probability: p / sum.max(1e-12),
                normal: n,
                height_m: (v0 - centre).dot(&n).abs(),
            }
        })
        .collect();
    rests.sort_by(|a, b| {
        b.probability
            .total_cmp(&a.probability)
            .then(a.height_m.total_cmp(&b.height_m))
    });
    rests
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    fn rests_of(mesh: &Mesh, centre: Point3<f32>) -> Vec<StableRest> {
        let tris: Vec<[usize; 3]> = mesh
            .triangles
            .iter()
            .map(|t| t.map(|i| i as usize))
            .collect();
        stable_rests(&mesh.vertices, &tris, &centre, 0.0)
    }

    #[test]
    fn a_cube_has_six_equal_rests_and_a_box_prefers_its_broad_faces() {
        let cube = Mesh::cuboid(Vector3::new(0.05, 0.05, 0.05));
        let r = rests_of(&cube, Point3::origin());
        assert_eq!(r.len(), 6);
        for rest in &r {
            assert!((rest.probability - 1.0 / 6.0).abs() < 1e-3, "{rest:?}");
            assert!((rest.rotation * rest.normal + Vector3::z()).norm() < 1e-5);
        }
        let slab = Mesh::cuboid(Vector3::new(0.05, 0.05, 0.01));
        let r = rests_of(&slab, Point3::origin());
        let flat: f32 = r
            .iter()
            .filter(|x| x.normal.z.abs() > 0.99)
            .map(|x| x.probability)
            .sum();
        assert!(flat > 0.6, "the two broad faces take {flat}");
    }

    #[test]
    fn a_centre_of_mass_over_no_facet_tips_the_body_onto_a_neighbour() {
        // A leaning block: a 20 x 20 mm base, its 20 x 20 mm top 100 mm up and
        // 50 mm over. Its centre of mass is over no part of the base, so it
        // cannot stand; the base's share of drops goes to its neighbours.
        let mut points = Vec::new();
        for (x, z) in [(0.0, 0.0), (0.05, 0.1)] {
            for (dx, dy) in [(-0.01, -0.01), (0.01, -0.01), (-0.01, 0.01), (0.01, 0.01)] {
                points.push(Point3::new(x + dx, dy, z));
            }
        }
        let (v, t) = hull(&points).unwrap();
        let centre = Point3::new(0.025, 0.0, 0.05);
        let r = stable_rests(&v, &t, &centre, 0.0);
        assert!(!r.is_empty());
        assert!(
            r.iter().all(|x| x.normal.z > -0.99),
            "stands on its base: {r:?}"
        );
        let sum: f32 = r.iter().map(|x| x.probability).sum();
        assert!((sum - 1.0).abs() < 1e-4);
    }
}
