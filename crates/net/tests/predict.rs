//! The host inference path (`Predictor::predict`) against the tensor path (`HoiNet::forward`).

use behave_net::{HoiNet, NetConfig, NetInput, Predictions, Predictor};
use burn::module::{Module, ModuleMapper, Param};
use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Perturbs every float tensor of a module (weights, biases, BatchNorm affine and running
/// statistics) so that no parameter keeps its initial value (gamma = 1, mean = 0, ...).
struct Perturb(ChaCha8Rng);

impl ModuleMapper for Perturb {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let (id, t, mapper) = param.consume();
        let dims = t.dims();
        let device = t.device();
        let v: Vec<f32> = t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
        let v: Vec<f32> = v
            .into_iter()
            .map(|x| {
                let u: f32 = self.0.random_range(-1.0..1.0);
                // Vectors (biases, BatchNorm): shift (variances stay ≥ 0.7); weights: scale.
                if D == 1 { x + 0.3 * u } else { x * (1.0 + 0.5 * u) }
            })
            .collect();
        Param::from_mapped_value(id, Tensor::from_data(TensorData::new(v, dims), &device), mapper)
    }
}

type Cloud = Vec<[f32; 3]>;

/// A human-sized and an object-sized blob of points and queries around them.
fn clouds(seed: u64) -> (Cloud, Cloud, Cloud) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut around = |c: [f32; 3], r: f32, n: usize| -> Cloud {
        (0..n).map(|_| std::array::from_fn(|a| c[a] + rng.random_range(-r..r))).collect()
    };
    let human = around([0.0, 0.0, 2.0], 0.5, 3000);
    let object = around([0.5, -0.3, 2.1], 0.2, 1000);
    // Queries inside the grid, near its faces, and some outside (they read zero features).
    let mut query = around([0.1, -0.1, 2.0], 1.05, 1500);
    query.push([f32::NAN, 0.0, 2.0]);
    (human, object, query)
}

fn assert_close(a: &Predictions, b: &Predictions, tol: f32) {
    let close = |x: f32, y: f32, what: &str, i: usize| {
        assert!((x - y).abs() <= tol * (1.0 + y.abs()), "{what}[{i}]: host {x} vs tensor {y}");
    };
    assert_eq!(a.dist_human.len(), b.dist_human.len());
    for i in 0..a.dist_human.len() {
        close(a.dist_human[i], b.dist_human[i], "dist_human", i);
        close(a.dist_object[i], b.dist_object[i], "dist_object", i);
        for k in 0..3 {
            close(a.correspondence[i][k], b.correspondence[i][k], "correspondence", i);
        }
        for k in 0..9 {
            close(a.orientation[i][k], b.orientation[i][k], "orientation", i);
        }
    }
    assert_eq!(a.part_probs.len(), b.part_probs.len());
    for (i, (x, y)) in a.part_probs.iter().zip(&b.part_probs).enumerate() {
        close(*x, *y, "part_probs", i);
    }
}

fn check(config: NetConfig, seed: u64) {
    let device = Device::flex();
    let net =
        HoiNet::seeded(&config, &device, seed).map(&mut Perturb(ChaCha8Rng::seed_from_u64(seed)));
    let predictor = Predictor::new(&net, config.clone());
    let (human, object, query) = clouds(seed);
    let input = NetInput::new(&human, &object, config.resolution).unwrap();
    let fast = predictor.predict(&input, &query);
    let reference = predictor.predict_reference(&input, &query);
    assert!(fast.dist_human.iter().any(|d| d.abs() > 1e-3), "outputs are not trivial");
    assert_close(&fast, &reference, 1e-5);
    // The distance-only call gives the same distances, and an encoded frame the same values.
    let (dh, dob) = predictor.predict_distances(&input, &query);
    assert_eq!((dh, dob), (fast.dist_human.clone(), fast.dist_object.clone()));
    let enc = predictor.encode(&input);
    assert_eq!(predictor.predict_encoded(&enc, &query[..700]).dist_object, fast.dist_object[..700]);
    assert!(predictor.predict(&input, &[]).dist_human.is_empty());
}

#[test]
fn host_path_equals_tensor_path_tiny() {
    check(NetConfig::tiny(), 3);
}

#[test]
fn host_path_equals_tensor_path_lite() {
    check(NetConfig::lite(), 5);
}

#[test]
fn host_path_equals_tensor_path_shipped_weights() {
    let predictor = behave_net::shipped::predictor().unwrap();
    let (human, object, query) = clouds(9);
    let input = predictor.input(&human, &object).unwrap();
    let fast = predictor.predict(&input, &query);
    assert_close(&fast, &predictor.predict_reference(&input, &query), 1e-5);
}
