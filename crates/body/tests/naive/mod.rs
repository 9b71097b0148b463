//! A deliberately naive SMPL written straight from the formula (dense matrices, 4×4
//! homogeneous transforms, no code shared with `behave_body`), for the tests that compare the
//! crate's forward pass with an independent implementation (`independent.rs`, `smplh_file.rs`).

#![allow(dead_code)]

use behave_pyio::NdArray;
use std::collections::BTreeMap;

type M4 = [[f64; 4]; 4];

fn mul(a: &M4, b: &M4) -> M4 {
    let mut c = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..4 {
                c[i][j] += a[i][k] * b[k][j];
            }
        }
    }
    c
}

/// Textbook Rodrigues: R = cos θ I + sin θ [k]× + (1 − cos θ) k kᵀ.
fn rodrigues(w: &[f64]) -> [[f64; 3]; 3] {
    let t = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    if t < 1e-12 {
        return [[1.0, -w[2], w[1]], [w[2], 1.0, -w[0]], [-w[1], w[0], 1.0]];
    }
    let k = [w[0] / t, w[1] / t, w[2] / t];
    let (s, c) = t.sin_cos();
    let kx = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = if i == j { c } else { 0.0 } + s * kx[i][j] + (1.0 - c) * k[i] * k[j];
        }
    }
    r
}

/// Naive SMPL from the raw npz arrays. Returns (vertices, joints).
pub fn naive_smpl(
    a: &BTreeMap<String, NdArray>,
    pose: &[f64],
    betas: &[f64],
    trans: [f64; 3],
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let get = |k: &str| a[k].to_f64().unwrap();
    let vt = get("v_template");
    let sd = get("shapedirs");
    // An export without pose correctives has no `posedirs`: zeros, as an SMPL reader fills them.
    let pd = a.get("posedirs").map(|x| x.to_f64().unwrap()).unwrap_or_default();
    let jr = get("J_regressor");
    let w = get("weights");
    let kt = a["kintree_table"].to_i64().unwrap();
    let nv = a["v_template"].shape[0];
    let nb = a["shapedirs"].shape[2];
    let nj = a["kintree_table"].shape[1];
    let np = a.get("posedirs").map_or(0, |x| x.shape[2]);
    // 1. shape blend
    let mut vs = vt.clone();
    for i in 0..nv * 3 {
        for b in 0..betas.len() {
            vs[i] += sd[i * nb + b] * betas[b];
        }
    }
    // 2. joints from shaped vertices
    let mut jt = vec![[0.0; 3]; nj];
    for j in 0..nj {
        for v in 0..nv {
            for c in 0..3 {
                jt[j][c] += jr[j * nv + v] * vs[v * 3 + c];
            }
        }
    }
    // 3-4. rotations and pose feature
    let rs: Vec<[[f64; 3]; 3]> = (0..nj).map(|j| rodrigues(&pose[3 * j..3 * j + 3])).collect();
    let mut feat = Vec::new();
    for r in &rs[1..] {
        for (i, row) in r.iter().enumerate() {
            for (j, x) in row.iter().enumerate() {
                feat.push(x - if i == j { 1.0 } else { 0.0 });
            }
        }
    }
    // 5. pose blend
    let mut vp = vs.clone();
    for i in 0..nv * 3 {
        for p in 0..np {
            vp[i] += pd[i * np + p] * feat[p];
        }
    }
    // 6. chain
    let local = |j: usize, t: [f64; 3]| -> M4 {
        let r = rs[j];
        [
            [r[0][0], r[0][1], r[0][2], t[0]],
            [r[1][0], r[1][1], r[1][2], t[1]],
            [r[2][0], r[2][1], r[2][2], t[2]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    };
    let mut g: Vec<M4> = Vec::new();
    for j in 0..nj {
        let p = kt[j];
        if j == 0 {
            g.push(local(0, jt[0]));
        } else {
            let p = p as usize;
            let rel = [jt[j][0] - jt[p][0], jt[j][1] - jt[p][1], jt[j][2] - jt[p][2]];
            g.push(mul(&g[p], &local(j, rel)));
        }
    }
    let joints: Vec<[f64; 3]> =
        g.iter().map(|m| [m[0][3] + trans[0], m[1][3] + trans[1], m[2][3] + trans[2]]).collect();
    // 7. A_k = G_k [I | −J_k]
    let amat: Vec<M4> = (0..nj)
        .map(|j| {
            let mut t: M4 = [
                [1.0, 0.0, 0.0, -jt[j][0]],
                [0.0, 1.0, 0.0, -jt[j][1]],
                [0.0, 0.0, 1.0, -jt[j][2]],
                [0.0, 0.0, 0.0, 1.0],
            ];
            t = mul(&g[j], &t);
            t
        })
        .collect();
    // 8. skinning, 9. translation
    let verts = (0..nv)
        .map(|v| {
            let mut t = [[0.0; 4]; 4];
            for k in 0..nj {
                for r in 0..4 {
                    for c in 0..4 {
                        t[r][c] += w[v * nj + k] * amat[k][r][c];
                    }
                }
            }
            let x = [vp[v * 3], vp[v * 3 + 1], vp[v * 3 + 2], 1.0];
            let mut y = [0.0; 3];
            for r in 0..3 {
                y[r] = (0..4).map(|c| t[r][c] * x[c]).sum::<f64>() + trans[r];
            }
            y
        })
        .collect();
    (verts, joints)
}
