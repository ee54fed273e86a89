//! Tests of the graph's assembly: the marginal prior's gradient.

use nalgebra::{DMatrix, DVector, Isometry3, Vector3, Vector6};

use super::*;
use crate::estimation::smoother::block::BlockSystem;
use crate::estimation::smoother::variables::{Layout, SampleState, Values};

/// The marginal prior's gradient (the `Jᵀ(Hδ + g)` the fixed-lag
/// smoother relies on) against central differences of its cost.
#[test]
fn marginal_prior_gradient_against_central_differences() {
    for (bias, walk, calib) in [(false, 0, 0), (true, 0, 0), (true, 3, 0), (false, 2, 2)] {
        let layout = Layout { bias, walk, calib };
        let d = layout.dim();
        let lin = SampleState {
            bottom: Isometry3::new(Vector3::new(0.1, 0.0, 0.2), Vector3::new(0.2, -0.1, 0.3)),
            top: Isometry3::new(Vector3::new(0.0, 0.1, 0.35), Vector3::new(-0.3, 0.2, 0.1)),
            bias_bottom: Vector3::new(0.01, 0.0, 0.0),
            bias_top: Vector3::new(0.0, -0.01, 0.0),
            walk: [Vector3::new(1e-4, 0.0, 0.0); 3],
            calib: [Vector3::new(0.01, -0.02, 1e-3); 3],
        };
        let a = DMatrix::from_fn(d, d, |r, c| ((r * 7 + c * 3) % 11) as f64 / 11.0 - 0.4);
        let h = &a * a.transpose() + DMatrix::identity(d, d);
        let g = DVector::from_fn(d, |r, _| 0.1 * r as f64 - 0.5);
        let mut x = lin;
        x.bottom = crate::geometry::lie::retract(
            &x.bottom,
            &Vector6::new(0.2, -0.1, 0.3, 0.01, 0.02, -0.01),
        );
        x.top = crate::geometry::lie::retract(
            &x.top,
            &Vector6::new(-0.1, 0.25, 0.05, -0.02, 0.0, 0.03),
        );
        x.bias_bottom += Vector3::new(0.001, 0.002, -0.001);
        let values = Values {
            layout,
            samples: vec![x],
        };
        let graph = FactorGraph::new(
            values.clone(),
            Vec::new(),
            Some(MarginalPrior { lin, h, g }),
            None,
            0.02,
        )
        .unwrap();
        let mut sys = BlockSystem::zeros(1, d);
        graph.linearize(&values, &mut sys).unwrap();
        let step = 1e-6;
        for k in 0..d {
            let mut delta = vec![0.0; d];
            delta[k] = step;
            let fp = graph.cost(&values.retract(&delta).unwrap()).unwrap();
            delta[k] = -step;
            let fm = graph.cost(&values.retract(&delta).unwrap()).unwrap();
            let num = (fp - fm) / (2.0 * step);
            assert!(
                (num - sys.rhs[k]).abs() < 1e-6 * (1.0 + num.abs()),
                "bias {bias} k {k}: {num} vs {}",
                sys.rhs[k]
            );
        }
    }
}
