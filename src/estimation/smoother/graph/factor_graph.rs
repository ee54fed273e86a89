//! The factor graph ([`FactorGraph`]): its variables' initial values,
//! factors, optional marginal prior and pipe; its cost, linearisation,
//! optimisation ([`Solution`]) and marginal covariances.

use nalgebra::Isometry3;

use super::assemble::linearize_into;
use super::marginal_prior::{MarginalPrior, marginal_cost};
use super::validate::{bad, check_factor, check_initial, check_marginal};
use crate::estimation::smoother::block::BlockSystem;
use crate::estimation::smoother::error::SmootherError;
use crate::estimation::smoother::factors::Factor;
use crate::estimation::smoother::marginals::Marginals;
use crate::estimation::smoother::solver::{
    LeastSquares, LmOptions, LmReport, Termination, levenberg_marquardt,
};
use crate::estimation::smoother::variables::{Layout, Values};
use crate::geometry::pipe::Pipe;

/// A factor graph over `N` samples (the [`super`] module docs).
#[derive(Debug, Clone)]
pub struct FactorGraph {
    initial: Values,
    factors: Vec<Factor>,
    marginal: Option<MarginalPrior>,
    pipe: Option<Pipe>,
    dt: f64,
}

impl FactorGraph {
    /// A graph from its parts, validated: every key exists in `initial`'s
    /// layout and sample range, every factor touches one sample or two
    /// consecutive ones, noise dimensions match residuals, measurements are
    /// finite, robust parameters positive, wall factors have a pipe.
    pub fn new(
        initial: Values,
        factors: Vec<Factor>,
        marginal: Option<MarginalPrior>,
        pipe: Option<Pipe>,
        dt: f64,
    ) -> Result<Self, SmootherError> {
        check_initial(&initial, dt)?;
        for (fi, f) in factors.iter().enumerate() {
            check_factor(fi, f, &initial, pipe.is_some())?;
        }
        if let Some(m) = &marginal {
            check_marginal(m, initial.layout)?;
        }
        Ok(FactorGraph {
            initial,
            factors,
            marginal,
            pipe,
            dt,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.initial.len()
    }

    /// True when the graph has no samples (never, for a validated graph).
    pub fn is_empty(&self) -> bool {
        self.initial.is_empty()
    }

    /// Which variables each sample holds.
    pub fn layout(&self) -> Layout {
        self.initial.layout
    }

    /// The initial values (dead reckoning for [`super::build_graph`]).
    pub fn initial(&self) -> &Values {
        &self.initial
    }

    /// The factors.
    pub fn factors(&self) -> &[Factor] {
        &self.factors
    }

    /// The marginal prior on sample 0 (fixed-lag windows only).
    pub fn marginal_prior(&self) -> Option<&MarginalPrior> {
        self.marginal.as_ref()
    }

    /// The pipe used by wall factors.
    pub fn pipe(&self) -> Option<&Pipe> {
        self.pipe.as_ref()
    }

    /// Sample period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Total tangent dimension `N d`.
    pub fn dim(&self) -> usize {
        self.initial.dim()
    }

    fn check_values(&self, values: &Values) -> Result<(), SmootherError> {
        if values.layout != self.layout() || values.len() != self.len() {
            return Err(bad(
                "values",
                (values.layout, values.len()),
                "must have the graph's layout and sample count",
            ));
        }
        Ok(())
    }

    /// Total cost `Σ ρ(‖r̃‖)` (`½‖r̃‖²` for Gaussian factors), plus the
    /// marginal prior's; GTSAM's `graph.error(values)`.
    pub fn cost(&self, values: &Values) -> Result<f64, SmootherError> {
        self.check_values(values)?;
        let pipe = self.pipe.as_ref();
        let mut c: f64 = self
            .factors
            .iter()
            .map(|f| f.loss(values, pipe).unwrap_or(0.0))
            .sum();
        if let Some(m) = &self.marginal {
            c += marginal_cost(m, values);
        }
        Ok(c)
    }

    /// All whitened residuals `L⁻¹ r` (no robust weights), factor by factor
    /// (for reference solvers and diagnostics).
    pub fn whitened_residuals(&self, values: &Values) -> Result<Vec<f64>, SmootherError> {
        self.check_values(values)?;
        let pipe = self.pipe.as_ref();
        Ok(self
            .factors
            .iter()
            .flat_map(|f| f.whitened(values, pipe).unwrap_or_default())
            .collect())
    }

    /// Assemble `H = Σ J̃ᵀ J̃` and `g = Σ J̃ᵀ r̃` (whitened, robust-weighted)
    /// at `values` into `sys`; returns the cost.
    pub fn linearize(&self, values: &Values, sys: &mut BlockSystem) -> Result<f64, SmootherError> {
        self.check_values(values)?;
        let d = self.layout().dim();
        if sys.n != self.len() || sys.d != d {
            *sys = BlockSystem::zeros(self.len(), d);
        } else {
            sys.clear();
        }
        Ok(linearize_into(
            &self.factors,
            self.marginal.as_ref(),
            self.pipe.as_ref(),
            values,
            sys,
        ))
    }

    /// Optimise from the initial values (Levenberg–Marquardt,
    /// [`crate::estimation::smoother::solver`]).
    pub fn optimize(&self, opts: &LmOptions) -> Result<Solution<'_>, SmootherError> {
        self.optimize_from(self.initial.clone(), opts)
    }

    /// Optimise from `start`.
    pub fn optimize_from(
        &self,
        start: Values,
        opts: &LmOptions,
    ) -> Result<Solution<'_>, SmootherError> {
        self.check_values(&start)?;
        let rep = levenberg_marquardt(self, start, opts)?;
        Ok(Solution::new(self, rep))
    }

    /// Marginal covariances at `values` (normally the optimum): the diagonal
    /// blocks of the inverse of the undamped information matrix.
    pub fn marginals(&self, values: &Values) -> Result<Marginals, SmootherError> {
        let mut sys = BlockSystem::zeros(self.len(), self.layout().dim());
        self.linearize(values, &mut sys)?;
        let f = sys
            .factor(0.0)
            .map_err(|sample| SmootherError::NotPositiveDefinite { sample })?;
        Ok(Marginals::from_factor(self.layout(), &f))
    }
}

/// The optimiser's view of the graph ([`crate::estimation::smoother::solver`]).
impl LeastSquares for FactorGraph {
    fn samples(&self) -> usize {
        self.len()
    }

    fn block_dim(&self) -> usize {
        self.layout().dim()
    }

    fn cost(&self, values: &Values) -> Result<f64, SmootherError> {
        FactorGraph::cost(self, values)
    }

    fn linearize(&self, values: &Values, sys: &mut BlockSystem) -> Result<f64, SmootherError> {
        FactorGraph::linearize(self, values, sys)
    }
}

/// The result of [`FactorGraph::optimize`].
#[derive(Debug, Clone)]
pub struct Solution<'g> {
    graph: &'g FactorGraph,
    /// Every optimised variable.
    pub values: Values,
    /// Optimised `B(i)`.
    pub bottom: Vec<Isometry3<f64>>,
    /// Optimised `T(i)`.
    pub top: Vec<Isometry3<f64>>,
    /// Accepted LM steps.
    pub iterations: usize,
    /// Cost at the initial values.
    pub initial_cost: f64,
    /// Cost at the optimum (`Σ ρ`, GTSAM's `graph.error`).
    pub final_cost: f64,
    /// Why the optimiser stopped.
    pub termination: Termination,
    /// Cost after each accepted step (first entry: the initial cost).
    pub cost_history: Vec<f64>,
}

impl<'g> Solution<'g> {
    pub(crate) fn new(graph: &'g FactorGraph, rep: LmReport) -> Self {
        Solution {
            graph,
            bottom: rep.values.samples.iter().map(|s| s.bottom).collect(),
            top: rep.values.samples.iter().map(|s| s.top).collect(),
            values: rep.values,
            iterations: rep.iterations,
            initial_cost: rep.initial_cost,
            final_cost: rep.final_cost,
            termination: rep.termination,
            cost_history: rep.cost_history,
        }
    }

    /// Marginal covariances of every variable at the optimum (6 × 6 per
    /// pose, rotation first; see [`Marginals`]).
    pub fn marginals(&self) -> Result<Marginals, SmootherError> {
        self.graph.marginals(&self.values)
    }

    /// The graph this solves.
    pub fn graph(&self) -> &'g FactorGraph {
        self.graph
    }
}
