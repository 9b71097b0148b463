//! Damped Gauss–Newton / Levenberg–Marquardt over [`Term`]s.
//!
//! Each outer iteration: (1) evaluate the model at the current state (no Jacobians) and let every
//! term [`Term::prepare`] itself (recompute closest points, visibility, ...); (2) evaluate again
//! with exact Jacobians of exactly the vertices the terms asked for; (3) assemble the IRLS-weighted
//! normal equations `(JᵀWJ + λ D) δ = −JᵀWr` in parallel over residual chunks, exploiting the
//! sparsity of the rows (only non-zero entries enter the outer products); (4) try the step on the
//! free parameters and accept it when the cost (with the prepared correspondences) drops, else
//! raise λ and retry. It stops on a small relative cost decrease, a small step or the iteration cap.
//!
//! The cost is `E = Σ_terms w_t Σ_groups ρ_t(‖r_g‖²)`; terms report their own share.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{FitError, Result};
use crate::model::{BodyModel, Eval};
use crate::params::{Blocks, Layout, State};
use crate::robust::Loss;

/// Residual rows of one term: `r` (length `n`) and, when Jacobians are wanted, the row-major
/// `n × total` Jacobian over the full parameter vector (see [`crate::params`]).
#[derive(Debug, Clone, Default)]
pub struct Residuals {
    /// Number of columns (the full parameter count).
    pub cols: usize,
    /// Whether Jacobian rows are stored.
    pub with_jacobian: bool,
    /// Residual values.
    pub r: Vec<f64>,
    /// Jacobian rows, row-major (`r.len() × cols`), empty without Jacobians.
    pub j: Vec<f64>,
}

impl Residuals {
    /// Empty residuals for `cols` parameters.
    pub fn new(cols: usize, with_jacobian: bool) -> Residuals {
        Residuals { cols, with_jacobian, r: Vec::new(), j: Vec::new() }
    }
    /// Appends a residual; returns its (zeroed) Jacobian row, or an empty slice without Jacobians.
    pub fn push(&mut self, r: f64) -> &mut [f64] {
        self.r.push(r);
        if self.with_jacobian {
            let n = self.j.len();
            self.j.resize(n + self.cols, 0.0);
            &mut self.j[n..]
        } else {
            &mut []
        }
    }
    /// Appends all rows of `other` (same column count).
    pub fn append(&mut self, mut other: Residuals) {
        self.r.append(&mut other.r);
        self.j.append(&mut other.j);
    }
    /// Number of residuals.
    pub fn len(&self) -> usize {
        self.r.len()
    }
    /// True when there are no residuals.
    pub fn is_empty(&self) -> bool {
        self.r.is_empty()
    }
}

/// One energy term. Implement this to add a residual to the fit (the network-guided terms of the
/// next issue plug in here): the solver handles weights, robust losses, blocks and iterations.
pub trait Term: Send + Sync {
    /// Short name used in reports and configs (e.g. `scan_to_body`).
    fn name(&self) -> &str;
    /// Residual group size: the robust loss acts on the norm of each group of `dim` residuals.
    fn dim(&self) -> usize {
        1
    }
    /// Term weight `w_t ≥ 0`.
    fn weight(&self) -> f64;
    /// Robust loss of the groups.
    fn loss(&self) -> Loss {
        Loss::L2
    }
    /// Whether the term reads the posed body (lets object-only problems skip the body).
    fn uses_body(&self) -> bool {
        true
    }
    /// Recomputes data associations (closest points, visibility) at `eval` (no Jacobians).
    fn prepare(&mut self, _eval: &Eval) -> Result<()> {
        Ok(())
    }
    /// Appends the body vertices whose Jacobians [`Term::evaluate`] needs.
    fn vertices_needed(&self, _out: &mut Vec<u32>) {}
    /// Appends residuals (and, if `out.with_jacobian`, their rows) at `eval` to `out`.
    /// Must use only the associations of the last `prepare`, so the cost is a function of the state.
    fn evaluate(&self, eval: &Eval, out: &mut Residuals) -> Result<()>;
}

/// Solver settings (iteration caps and convergence thresholds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverConfig {
    /// Maximum outer iterations (Jacobian evaluations).
    pub max_iters: usize,
    /// Stop when the relative cost decrease of an accepted step is below this.
    pub rel_tol: f64,
    /// Stop when the step norm (radians/metres mixed) is below this.
    pub step_tol: f64,
    /// Initial damping λ (relative to the diagonal of JᵀWJ).
    pub lambda0: f64,
    /// Maximum damping retries per iteration.
    pub max_retries: usize,
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig { max_iters: 20, rel_tol: 1e-4, step_tol: 1e-6, lambda0: 1e-3, max_retries: 8 }
    }
}

/// Energy of one term after a solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TermReport {
    /// Term name.
    pub name: String,
    /// Weighted robust cost `w_t Σ ρ(‖r_g‖²)`.
    pub cost: f64,
    /// Number of residual groups.
    pub groups: usize,
}

/// Outcome of a solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Outer iterations run.
    pub iterations: usize,
    /// Why it stopped: `rel_tol`, `step_tol`, `max_iters`, `no_decrease`, `no_params`.
    pub stop: String,
    /// Total cost at the start (first associations).
    pub initial_cost: f64,
    /// Total cost at the end (last associations).
    pub final_cost: f64,
    /// Per-term energies at the end.
    pub terms: Vec<TermReport>,
}

/// A fitting problem: a model, terms and the free blocks.
pub struct Problem<'a> {
    /// The body model.
    pub model: &'a dyn BodyModel,
    /// The energy terms.
    pub terms: Vec<Box<dyn Term + 'a>>,
    /// Which blocks are optimised.
    pub blocks: Blocks,
}

impl<'a> Problem<'a> {
    /// A problem with no terms yet.
    pub fn new(model: &'a dyn BodyModel, blocks: Blocks) -> Problem<'a> {
        Problem { model, terms: Vec::new(), blocks }
    }
    /// Adds a term (terms with weight 0 are dropped).
    pub fn add(&mut self, term: impl Term + 'a) {
        if term.weight() > 0.0 {
            self.terms.push(Box::new(term));
        }
    }
    fn uses_body(&self) -> bool {
        self.terms.iter().any(|t| t.uses_body())
    }
    fn eval(&self, state: &State, ids: Option<&[u32]>) -> Result<Eval> {
        Eval::new(self.model, state, self.uses_body(), ids)
    }
    /// Prepares every term at `state` and returns the evaluation used.
    pub fn prepare(&mut self, state: &State) -> Result<Eval> {
        let e = self.eval(state, None)?;
        for t in self.terms.iter_mut() {
            t.prepare(&e)?;
        }
        Ok(e)
    }
    /// Evaluates every term (in parallel), with or without Jacobians.
    pub fn residuals(&self, eval: &Eval) -> Result<Vec<Residuals>> {
        let cols = eval.layout.total();
        self.terms
            .par_iter()
            .map(|t| {
                let mut out = Residuals::new(cols, eval.with_jacobian);
                t.evaluate(eval, &mut out)?;
                Ok(out)
            })
            .collect()
    }
    /// Per-term costs at a state with the current associations.
    pub fn term_costs(&self, eval: &Eval) -> Result<Vec<TermReport>> {
        let res = self.residuals(eval)?;
        Ok(self.terms.iter().zip(&res).map(|(t, r)| report(t.as_ref(), r)).collect())
    }
}

fn groups(t: &dyn Term, r: &Residuals) -> impl Iterator<Item = (usize, f64)> {
    let d = t.dim().max(1);
    (0..r.len() / d).map(move |g| (g, r.r[g * d..(g + 1) * d].iter().map(|x| x * x).sum()))
}

fn report(t: &dyn Term, r: &Residuals) -> TermReport {
    let loss = t.loss();
    let cost: f64 = groups(t, r).map(|(_, s)| loss.rho(s)).sum::<f64>() * t.weight();
    TermReport { name: t.name().to_string(), cost, groups: r.len() / t.dim().max(1) }
}

fn total(reports: &[TermReport]) -> f64 {
    reports.iter().map(|r| r.cost).sum()
}

/// Accumulates `H += Σ w JᵀJ`, `g += Σ w Jᵀr` over the free columns (`col_map[i]` = position of
/// parameter `i` among the free ones, or `usize::MAX`), upper triangle only.
pub(crate) fn normal_equations(
    terms: &[Box<dyn Term + '_>],
    res: &[Residuals],
    col_map: &[usize],
    m: usize,
) -> (DMatrix<f64>, DVector<f64>) {
    // Fixed chunks and an in-order sum keep the result bit-identical across runs and thread
    // counts (resumed runs must reproduce their outputs exactly).
    const CHUNK: usize = 512;
    let mut jobs = Vec::new();
    for (t, r) in terms.iter().zip(res) {
        let d = t.dim().max(1);
        let groups = r.len() / d;
        let mut g0 = 0;
        while g0 < groups {
            let g1 = (g0 + CHUNK).min(groups);
            jobs.push((t.as_ref(), r, d, g0, g1));
            g0 = g1;
        }
    }
    let partials: Vec<(Vec<f64>, Vec<f64>)> = jobs
        .par_iter()
        .map(|&(t, r, d, g0, g1)| {
            let (mut h, mut g) = (vec![0.0; m * m], vec![0.0; m]);
            let loss = t.loss();
            let w_t = t.weight();
            let mut nz: Vec<(usize, f64)> = Vec::with_capacity(m);
            for gi in g0..g1 {
                let rows = gi * d..(gi + 1) * d;
                let s: f64 = r.r[rows.clone()].iter().map(|x| x * x).sum();
                let w = w_t * loss.weight(s);
                if w == 0.0 || !w.is_finite() {
                    continue;
                }
                for row in rows {
                    nz.clear();
                    let jr = &r.j[row * r.cols..(row + 1) * r.cols];
                    for (i, &x) in jr.iter().enumerate() {
                        if x != 0.0 && col_map[i] != usize::MAX {
                            nz.push((col_map[i], x));
                        }
                    }
                    let rv = r.r[row];
                    for (a, &(ia, xa)) in nz.iter().enumerate() {
                        let wxa = w * xa;
                        g[ia] += wxa * rv;
                        for &(ib, xb) in &nz[a..] {
                            let (lo, hi) = if ia <= ib { (ia, ib) } else { (ib, ia) };
                            h[lo * m + hi] += wxa * xb;
                        }
                    }
                }
            }
            (h, g)
        })
        .collect();
    let (mut h, mut g) = (vec![0.0; m * m], vec![0.0; m]);
    for (hp, gp) in &partials {
        h.iter_mut().zip(hp).for_each(|(a, b)| *a += b);
        g.iter_mut().zip(gp).for_each(|(a, b)| *a += b);
    }
    let mut hm = DMatrix::from_fn(m, m, |i, j| if i <= j { h[i * m + j] } else { h[j * m + i] });
    hm.fill_lower_triangle_with_upper_triangle();
    (hm, DVector::from_vec(g))
}

/// Minimises the problem's energy starting from `state`; returns the final state and a report.
pub fn solve(problem: &mut Problem, state: State, cfg: &SolverConfig) -> Result<(State, Report)> {
    let layout: Layout = problem.model.layout();
    if !state.is_finite() {
        return Err(FitError::Invalid("initial state has non-finite values".into()));
    }
    let active = problem.blocks.active(&layout);
    let m = active.len();
    let mut col_map = vec![usize::MAX; layout.total()];
    for (k, &i) in active.iter().enumerate() {
        col_map[i] = k;
    }
    let mut state = state;
    let mut lambda = cfg.lambda0;
    let mut stop = "max_iters".to_string();
    let mut initial_cost = f64::NAN;
    let mut iterations = 0;
    let needs_body_jac = active.iter().any(|&i| i < layout.body_len());
    for it in 0..cfg.max_iters.max(1) {
        iterations = it + 1;
        problem.prepare(&state)?;
        let mut ids = Vec::new();
        for t in &problem.terms {
            t.vertices_needed(&mut ids);
        }
        ids.sort_unstable();
        ids.dedup();
        let eval = if needs_body_jac && problem.uses_body() {
            problem.eval(&state, Some(&ids))?
        } else {
            let mut e = problem.eval(&state, None)?;
            e.with_jacobian = true;
            e
        };
        let res = problem.residuals(&eval)?;
        let reports: Vec<TermReport> =
            problem.terms.iter().zip(&res).map(|(t, r)| report(t.as_ref(), r)).collect();
        let cost0 = total(&reports);
        if it == 0 {
            initial_cost = cost0;
        }
        if m == 0 {
            stop = "no_params".into();
            break;
        }
        if !cost0.is_finite() {
            return Err(FitError::Solver(format!("non-finite cost at iteration {it}")));
        }
        let (h, g) = normal_equations(&problem.terms, &res, &col_map, m);
        let diag: Vec<f64> = (0..m).map(|i| h[(i, i)]).collect();
        let max_diag = diag.iter().cloned().fold(0.0, f64::max).max(1e-12);
        let mut accepted = None;
        for _ in 0..=cfg.max_retries {
            let mut a = h.clone();
            for i in 0..m {
                a[(i, i)] += lambda * diag[i].max(1e-6 * max_diag) + 1e-12;
            }
            let Some(chol) = a.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let delta = chol.solve(&(-&g));
            if delta.iter().any(|x| !x.is_finite()) {
                lambda *= 10.0;
                continue;
            }
            let trial = state.apply(&layout, &active, delta.as_slice());
            let te = problem.eval(&trial, None)?;
            let c1 = total(&problem.term_costs(&te)?);
            if c1.is_finite() && c1 < cost0 {
                accepted = Some((trial, c1, delta.norm()));
                lambda = (lambda / 3.0).max(1e-9);
                break;
            }
            lambda *= 4.0;
        }
        match accepted {
            None => {
                stop = "no_decrease".into();
                break;
            }
            Some((trial, c1, step)) => {
                state = trial;
                if (cost0 - c1) <= cfg.rel_tol * cost0.max(1e-300) {
                    stop = "rel_tol".into();
                    break;
                }
                if step < cfg.step_tol {
                    stop = "step_tol".into();
                    break;
                }
            }
        }
    }
    let e = problem.prepare(&state)?;
    let terms = problem.term_costs(&e)?;
    let final_cost = total(&terms);
    Ok((state, Report { iterations, stop, initial_cost, final_cost, terms }))
}
