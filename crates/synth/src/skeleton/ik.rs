//! Damped least-squares IK over chosen joint axes: position goals, palm/sole axis goals and
//! capsule points kept out of an object's distance field.

use super::*;

/// One IK goal: joint `effector` should reach `target` (metres, the frame of `trans`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// Joint index.
    pub effector: usize,
    /// Target position, metres.
    pub target: Vector3<f64>,
}

/// Points of the body kept out of an obstacle by [`solve_ik_goals`]: each `(a, b, t, radius)`
/// is the point `(1 − t) p_a + t p_b` between joints `a` and `b` with the body's radius there;
/// `sd(p)` gives the obstacle's signed distance at `p` and its gradient (unit, outward).
pub struct Avoid<'a> {
    /// The points, see above.
    pub points: Vec<(usize, usize, f64, f64)>,
    /// Clearance kept beyond the radius, metres.
    pub margin: f64,
    /// Signed distance and its gradient.
    pub sd: &'a SignedDistance<'a>,
}

/// A signed distance function returning the distance at a point and its gradient.
pub type SignedDistance<'a> = dyn Fn(&Vector3<f64>) -> (f64, Vector3<f64>) + 'a;

/// An orientation goal: joint `joint`'s local axis `axis` should point along `dir` (world, unit);
/// the residual `weight (R axis − dir)` is in metres-equivalent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisGoal {
    /// Joint index.
    pub joint: usize,
    /// Unit axis in the joint's frame.
    pub axis: Vector3<f64>,
    /// Unit direction it should take, world.
    pub dir: Vector3<f64>,
    /// Weight, metres per unit of direction error.
    pub weight: f64,
}

/// Regularised multi-goal IK: minimises `Σ |p_e − target_e|² + Σ_k (μ_k (q_k − q0_k))²` (plus,
/// with `avoid`, the squared depth of each avoided point inside its obstacle margin, and the
/// [`AxisGoal`] residuals of `axes`) over the
/// `dofs` (within their limits) by Levenberg–Marquardt with the analytic Jacobian, where `q0` is
/// the pose on entry and `mu[k]` (metres per radian) the stiffness of DOF `k`.
///
/// The stiffness term makes the solution unique and a continuous function of the targets (so a
/// motion stays smooth when every instant is solved independently), and lets stiff DOFs move
/// only when the soft ones cannot reach. Returns the largest remaining goal distance, metres.
#[allow(clippy::too_many_arguments)]
pub fn solve_ik_goals(
    skel: &Skeleton,
    pose: &mut [f64],
    trans: &Vector3<f64>,
    goals: &[Goal],
    dofs: &[Dof],
    mu: &[f64],
    iters: usize,
    avoid: Option<&Avoid>,
    axes: &[AxisGoal],
) -> f64 {
    let n = dofs.len();
    let ng = 3 * goals.len();
    let pts: &[(usize, usize, f64, f64)] = avoid.map_or(&[], |a| &a.points);
    let na = pts.len();
    let nx = 3 * axes.len();
    let m = ng + na + nx + n;
    let q0: Vec<f64> = dofs.iter().map(|d| pose[d.index]).collect();
    // Whether joint `k` moves joint `e` (is `e` or one of its ancestors).
    let moves = |k: usize, e: usize| {
        let mut x = e as i32;
        while x >= 0 {
            if x as usize == k {
                return true;
            }
            x = skel.parents[x as usize];
        }
        false
    };
    let chains: Vec<Vec<bool>> = dofs
        .iter()
        .map(|d| goals.iter().map(|g| moves(d.index / 3, g.effector)).collect())
        .collect();
    let xchains: Vec<Vec<bool>> =
        dofs.iter().map(|d| axes.iter().map(|x| moves(d.index / 3, x.joint)).collect()).collect();
    let pchains: Vec<Vec<[bool; 2]>> = dofs
        .iter()
        .map(|d| pts.iter().map(|p| [moves(d.index / 3, p.0), moves(d.index / 3, p.1)]).collect())
        .collect();
    // Residuals, and for the avoided points their gradients (zero when clear).
    let resid = |pose: &[f64], f: &JointFrames| -> (nalgebra::DVector<f64>, Vec<Vector3<f64>>) {
        let mut r = nalgebra::DVector::zeros(m);
        for (g, goal) in goals.iter().enumerate() {
            let e = f.pos[goal.effector] - goal.target;
            for c in 0..3 {
                r[3 * g + c] = e[c];
            }
        }
        let mut grads = vec![Vector3::zeros(); na];
        if let Some(av) = avoid {
            for (i, &(a, b, t, rad)) in pts.iter().enumerate() {
                let p = f.pos[a] * (1.0 - t) + f.pos[b] * t;
                let (d, g) = (av.sd)(&p);
                let pen = rad + av.margin - d;
                if pen > 0.0 {
                    r[ng + i] = pen;
                    grads[i] = g;
                }
            }
        }
        for (i, x) in axes.iter().enumerate() {
            let e = (f.rot[x.joint] * x.axis - x.dir) * x.weight;
            for c in 0..3 {
                r[ng + na + 3 * i + c] = e[c];
            }
        }
        for (k, d) in dofs.iter().enumerate() {
            r[ng + na + nx + k] = mu[k] * (pose[d.index] - q0[k]);
        }
        (r, grads)
    };
    let mut f = skel.fk(pose, trans);
    let (mut r, mut grads) = resid(pose, &f);
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3f64;
    let mut backup = vec![0.0; n];
    for _ in 0..iters {
        if cost < 1e-14 {
            break;
        }
        let mut jac = nalgebra::DMatrix::<f64>::zeros(m, n);
        for (col, d) in dofs.iter().enumerate() {
            let (k, c) = (d.index / 3, d.index % 3);
            let w = Vector3::new(pose[3 * k], pose[3 * k + 1], pose[3 * k + 2]);
            let dr = rotation::exp_derivative(&w)[c];
            let rk = rotation::exp(&w);
            let par = skel.parents[k];
            let rp = if par < 0 { Matrix3::identity() } else { f.rot[par as usize] };
            // p_e − p_k = R_p R_k v with v fixed, so ∂p_e/∂w_c = R_p ∂R_k/∂w_c R_kᵀ R_pᵀ (p_e − p_k).
            let a = rp * dr * rk.transpose() * rp.transpose();
            let dp = |x: usize| a * (f.pos[x] - f.pos[k]);
            for (g, goal) in goals.iter().enumerate() {
                if chains[col][g] {
                    let v = dp(goal.effector);
                    for rr in 0..3 {
                        jac[(3 * g + rr, col)] = v[rr];
                    }
                }
            }
            for (i, &(pa, pb, t, _)) in pts.iter().enumerate() {
                if grads[i] != Vector3::zeros() {
                    let mut v = Vector3::zeros();
                    if pchains[col][i][0] {
                        v += dp(pa) * (1.0 - t);
                    }
                    if pchains[col][i][1] {
                        v += dp(pb) * t;
                    }
                    jac[(ng + i, col)] = -grads[i].dot(&v);
                }
            }
            for (i, x) in axes.iter().enumerate() {
                if xchains[col][i] {
                    let v = a * (f.rot[x.joint] * x.axis) * x.weight;
                    for rr in 0..3 {
                        jac[(ng + na + 3 * i + rr, col)] = v[rr];
                    }
                }
            }
            jac[(ng + na + nx + col, col)] = mu[col];
        }
        let jt = jac.transpose();
        let grad = &jt * &r;
        let jtj = &jt * &jac;
        let mut improved = false;
        while lambda < 1e4 {
            // Projected LM with an active set: a DOF at a limit that the step would push
            // further out is held fixed and the step re-solved without it.
            let mut fixed = vec![false; n];
            let mut step = nalgebra::DVector::zeros(n);
            for _ in 0..4 {
                let mut a = jtj.clone();
                let mut g = grad.clone();
                for k in 0..n {
                    a[(k, k)] += lambda * (1.0 + a[(k, k)]);
                    if fixed[k] {
                        for c in 0..n {
                            a[(k, c)] = 0.0;
                            a[(c, k)] = 0.0;
                        }
                        a[(k, k)] = 1.0;
                        g[k] = 0.0;
                    }
                }
                let Some(st) = a.lu().solve(&g) else { break };
                step = st;
                let mut changed = false;
                for (c, d) in dofs.iter().enumerate() {
                    let x = pose[d.index];
                    let out = (x <= d.lo + 1e-12 && step[c] > 0.0)
                        || (x >= d.hi - 1e-12 && step[c] < 0.0);
                    if out && !fixed[c] {
                        fixed[c] = true;
                        changed = true;
                    }
                }
                if !changed {
                    break;
                }
            }
            for (c, d) in dofs.iter().enumerate() {
                backup[c] = pose[d.index];
                let s = (-step[c]).clamp(-0.3, 0.3);
                pose[d.index] = (pose[d.index] + s).clamp(d.lo, d.hi);
            }
            let f_new = skel.fk(pose, trans);
            let (r_new, g_new) = resid(pose, &f_new);
            let c_new = r_new.norm_squared();
            if c_new < cost {
                improved = cost - c_new > 1e-15;
                f = f_new;
                r = r_new;
                grads = g_new;
                cost = c_new;
                lambda = (lambda * 0.3).max(1e-7);
                break;
            }
            for (c, d) in dofs.iter().enumerate() {
                pose[d.index] = backup[c];
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    goals.iter().map(|g| (f.pos[g.effector] - g.target).norm()).fold(0.0, f64::max)
}
