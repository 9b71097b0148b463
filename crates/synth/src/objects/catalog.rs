//! Recipes of the 20 BEHAVE objects: primitives, dimensions, part names and colours.
//!
//! Object frame (all recipes): metres, x right, **y down** (like the BEHAVE world), z forward;
//! the object stands on the plane `y = 0` (its lowest point) and is centred in x and z, so an
//! upright object on the floor has a near-identity rotation in the k1 world. Chairs face −z
//! (a seated person looks toward −z), backpack straps are on the +z side.

use super::prims::{PartBuilder, cup, cylinder, sphere, torus, tube, y_to};
use nalgebra::Matrix3;

/// A part's display name and RGB colour.
pub type Part = (&'static str, [u8; 3]);

/// Flip about x: maps the local +y axis (up the primitive) onto world −y (up in the y-down frame).
fn up() -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0)
}

/// A cardboard box `sx × sy × sz` (sy = height) with a tape strip across the top.
fn cardboard(b: &mut PartBuilder, s: [f64; 3], e: f64) -> Vec<Part> {
    b.cuboid(0, s, [0.0, -s[1] / 2.0, 0.0], e);
    b.cuboid(1, [0.05, 0.004, s[2] + 0.002], [0.0, -s[1] - 0.001, 0.0], e);
    vec![("box", [176, 132, 84]), ("tape", [222, 210, 160])]
}

/// Four legs of radius `r` at `(±x, ±z)` from the floor up to height `h`.
fn legs(b: &mut PartBuilder, part: u8, r: f64, x: f64, z: f64, h: f64, e: f64) {
    for (sx, sz) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        b.rod(part, r, [sx * x, 0.0, sz * z], [sx * x, -h, sz * z], e);
    }
}

/// Builds object `name` with edge length `e` (metres); `None` for an unknown name.
pub fn build(name: &str, e: f64) -> Option<(PartBuilder, Vec<Part>)> {
    let mut b = PartBuilder::default();
    let parts: Vec<Part> = match name {
        "backpack" => {
            b.cuboid(0, [0.30, 0.42, 0.16], [0.0, -0.21, 0.0], e);
            b.cuboid(1, [0.24, 0.20, 0.05], [0.0, -0.14, -0.095], e);
            for x in [-0.08, 0.08] {
                b.cuboid(2, [0.05, 0.36, 0.016], [x, -0.22, 0.086], e);
            }
            b.add(3, torus(0.04, 0.008, e), y_to([0.0, 0.0, 1.0]), [0.0, -0.45, 0.0]);
            vec![
                ("body", [40, 70, 140]),
                ("pocket", [30, 50, 100]),
                ("straps", [20, 20, 20]),
                ("handle", [25, 25, 25]),
            ]
        }
        "basketball" => {
            b.add(0, sphere(0.12, e), Matrix3::identity(), [0.0, -0.12, 0.0]);
            b.add(1, torus(0.1195, 0.003, e), Matrix3::identity(), [0.0, -0.12, 0.0]);
            vec![("ball", [214, 110, 40]), ("seam", [30, 20, 15])]
        }
        "boxlarge" => cardboard(&mut b, [0.60, 0.42, 0.40], e),
        "boxlong" => cardboard(&mut b, [0.80, 0.22, 0.22], e),
        "boxmedium" => cardboard(&mut b, [0.42, 0.30, 0.32], e),
        "boxsmall" => cardboard(&mut b, [0.30, 0.22, 0.24], e),
        "boxtiny" => cardboard(&mut b, [0.20, 0.12, 0.16], e),
        "chairblack" => {
            b.cuboid(0, [0.46, 0.06, 0.46], [0.0, -0.44, 0.0], e);
            legs(&mut b, 2, 0.015, 0.20, 0.20, 0.41, e);
            for x in [-0.18, 0.18] {
                b.rod(3, 0.012, [x, -0.46, 0.215], [x, -0.56, 0.215], e);
            }
            b.cuboid(1, [0.44, 0.40, 0.05], [0.0, -0.74, 0.215], e);
            vec![
                ("seat", [30, 30, 34]),
                ("backrest", [38, 38, 44]),
                ("legs", [150, 150, 155]),
                ("posts", [120, 120, 125]),
            ]
        }
        "chairwood" => {
            b.cuboid(0, [0.42, 0.03, 0.40], [0.0, -0.435, 0.0], e);
            for (x, z, h) in
                [(-0.18, -0.17, 0.42), (0.18, -0.17, 0.42), (-0.18, 0.17, 0.88), (0.18, 0.17, 0.88)]
            {
                b.cuboid(2, [0.035, h, 0.035], [x, -h / 2.0, z], e);
            }
            for y in [0.58, 0.70, 0.82] {
                b.cuboid(1, [0.325, 0.05, 0.02], [0.0, -y, 0.17], e);
            }
            vec![("seat", [160, 110, 60]), ("backrest", [140, 95, 50]), ("legs", [120, 80, 42])]
        }
        "keyboard" => {
            b.cuboid(0, [0.44, 0.025, 0.14], [0.0, -0.0125, 0.0], e);
            for k in 0..5 {
                let z = -0.05 + 0.024 * k as f64;
                b.cuboid(1, [0.40, 0.010, 0.018], [0.0, -0.027, z], e);
            }
            vec![("base", [50, 50, 55]), ("keys", [200, 200, 205])]
        }
        "monitor" => {
            b.add(0, cylinder(0.10, 0.015, e), up(), [0.0, 0.0, 0.02]);
            b.cuboid(1, [0.05, 0.30, 0.03], [0.0, -0.16, 0.04], e);
            b.cuboid(2, [0.54, 0.33, 0.045], [0.0, -0.285, 0.0], e);
            b.cuboid(3, [0.50, 0.29, 0.004], [0.0, -0.285, -0.0235], e);
            vec![
                ("base", [45, 45, 48]),
                ("stand", [60, 60, 64]),
                ("frame", [25, 25, 28]),
                ("screen", [20, 40, 90]),
            ]
        }
        "plasticcontainer" => {
            b.cuboid(0, [0.54, 0.28, 0.38], [0.0, -0.14, 0.0], e);
            b.cuboid(1, [0.57, 0.03, 0.41], [0.0, -0.295, 0.0], e);
            for x in [-0.285, 0.285] {
                b.cuboid(2, [0.04, 0.03, 0.14], [x, -0.25, 0.0], e);
            }
            vec![("body", [200, 210, 220]), ("lid", [40, 120, 200]), ("handles", [40, 100, 170])]
        }
        "stool" => {
            b.add(0, cylinder(0.17, 0.04, e), up(), [0.0, -0.42, 0.0]);
            for (sx, sz) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                // Splayed legs: start 3 mm up so the tilted end disc stays above the floor.
                b.rod(1, 0.014, [sx * 0.15, -0.003, sz * 0.15], [sx * 0.10, -0.425, sz * 0.10], e);
            }
            b.add(2, torus(0.175, 0.009, e), Matrix3::identity(), [0.0, -0.20, 0.0]);
            vec![("seat", [170, 40, 40]), ("legs", [170, 170, 175]), ("ring", [140, 140, 145])]
        }
        "suitcase" => {
            b.cuboid(0, [0.42, 0.62, 0.24], [0.0, -0.34, 0.0], e);
            for (x, z) in [(-0.17, -0.09), (0.17, -0.09), (0.17, 0.09), (-0.17, 0.09)] {
                b.rod(2, 0.025, [x - 0.012, -0.025, z], [x + 0.012, -0.025, z], e);
            }
            for x in [-0.07, 0.07] {
                b.rod(1, 0.010, [x, -0.64, 0.0], [x, -0.69, 0.0], e);
            }
            b.rod(1, 0.013, [-0.08, -0.69, 0.0], [0.08, -0.69, 0.0], e);
            vec![("shell", [150, 30, 40]), ("handle", [30, 30, 30]), ("wheels", [20, 20, 20])]
        }
        "tablesmall" => {
            b.cuboid(0, [0.60, 0.025, 0.45], [0.0, -0.4875, 0.0], e);
            for (x, z) in [(-0.27, -0.195), (0.27, -0.195), (0.27, 0.195), (-0.27, 0.195)] {
                b.cuboid(1, [0.035, 0.475, 0.035], [x, -0.2375, z], e);
            }
            vec![("top", [230, 225, 215]), ("legs", [90, 70, 50])]
        }
        "tablesquare" => {
            b.cuboid(0, [0.75, 0.03, 0.75], [0.0, -0.725, 0.0], e);
            legs(&mut b, 1, 0.02, 0.33, 0.33, 0.71, e);
            vec![("top", [200, 160, 110]), ("legs", [60, 60, 62])]
        }
        "toolbox" => {
            b.cuboid(0, [0.42, 0.17, 0.22], [0.0, -0.085, 0.0], e);
            b.cuboid(1, [0.43, 0.035, 0.23], [0.0, -0.1875, 0.0], e);
            for x in [-0.09, 0.09] {
                b.rod(2, 0.010, [x, -0.20, 0.0], [x, -0.26, 0.0], e);
            }
            b.rod(2, 0.013, [-0.10, -0.26, 0.0], [0.10, -0.26, 0.0], e);
            vec![("body", [200, 30, 30]), ("lid", [170, 25, 25]), ("handle", [30, 30, 30])]
        }
        "trashbin" => {
            b.add(0, cup(0.15, 0.36, 0.008, e), up(), [0.0, 0.0, 0.0]);
            b.add(1, torus(0.146, 0.007, e), Matrix3::identity(), [0.0, -0.36, 0.0]);
            vec![("bin", [90, 110, 95]), ("rim", [60, 75, 65])]
        }
        "yogaball" => {
            b.add(0, sphere(0.325, e), Matrix3::identity(), [0.0, -0.325, 0.0]);
            vec![("ball", [120, 60, 170])]
        }
        "yogamat" => {
            b.add(0, tube(0.025, 0.075, 0.61, e), y_to([1.0, 0.0, 0.0]), [-0.305, -0.077, 0.0]);
            for x in [-0.16, 0.16] {
                b.add(1, torus(0.071, 0.006, e), y_to([1.0, 0.0, 0.0]), [x, -0.077, 0.0]);
            }
            vec![("mat", [60, 160, 150]), ("straps", [30, 30, 30])]
        }
        _ => return None,
    };
    Some((b, parts))
}
