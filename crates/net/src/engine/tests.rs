//! The engine against burn's autodiff path (values, every parameter gradient, running
//! statistics), finite differences, and its layers against direct definitions.

use burn::optim::GradientsParams;
use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::loss::{BatchTargets, loss};
use crate::model::host_vec;

/// A random batch of `b` samples with `n` points for `config` (a few points outside the grid,
/// distances on both sides of the clamp and of the orientation mask).
fn random_batch(config: &NetConfig, b: usize, n: usize, seed: u64, device: &Device) -> Batch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let r = config.resolution;
    let p = config.num_parts;
    let vox: Vec<f32> = (0..b * 2 * r * r * r)
        .map(|_| if rng.random::<f32>() < 0.15 { 1.0 } else { 0.0 })
        .collect();
    let pts: Vec<f32> = (0..b * n * 3).map(|_| rng.random_range(-1.1f32..1.1)).collect();
    let dist = |rng: &mut ChaCha8Rng| -> Vec<f32> {
        (0..b * n).map(|_| rng.random_range(0.0f32..0.3)).collect()
    };
    let dh = dist(&mut rng);
    let dob = dist(&mut rng);
    let parts: Vec<i64> = (0..b * n).map(|_| rng.random_range(0..p as i64)).collect();
    let corr: Vec<f32> = (0..b * 3 * n).map(|_| rng.random_range(-0.5f32..0.5)).collect();
    let orient: Vec<f32> = (0..b * 9).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    // Two alternatives per sample (its own axes and another target); sample 1 and later
    // supervise only the first axis (a continuous symmetry).
    let mut alts = Vec::new();
    for bi in 0..b {
        alts.extend_from_slice(&orient[bi * 9..bi * 9 + 9]);
        alts.extend((0..9).map(|_| rng.random_range(-1.0f32..1.0)));
    }
    let rows: Vec<f32> = (0..b * 9).map(|k| if k < 9 || k % 9 < 3 { 1.0 } else { 0.0 }).collect();
    Batch {
        voxels: Tensor::from_data(TensorData::new(vox, [b, 2, r, r, r]), device),
        points: Tensor::from_data(TensorData::new(pts, [b, n, 3]), device),
        targets: BatchTargets {
            dist_human: Tensor::from_data(TensorData::new(dh, [b, n]), device),
            dist_object: Tensor::from_data(TensorData::new(dob, [b, n]), device),
            parts: Tensor::from_data(TensorData::new(parts, [b, 1, n]), device),
            correspondence: Tensor::from_data(TensorData::new(corr, [b, 3, n]), device),
            orientation: Tensor::from_data(TensorData::new(orient, [b, 9, 1]), device),
            orientation_alternatives: Tensor::from_data(
                TensorData::new(alts, [b, 2, 9, 1]),
                device,
            ),
            orientation_rows: Tensor::from_data(TensorData::new(rows, [b, 1, 9, 1]), device),
        },
    }
}

/// burn's gradient of every parameter, in the engine's tensor order.
fn burn_grads(net: &HoiNet, grads: &GradientsParams) -> Vec<Vec<f32>> {
    let g1 = |p: &burn::module::Param<Tensor<1>>| host_vec(grads.get::<1>(p.id).expect("gradient"));
    let g3 = |p: &burn::module::Param<Tensor<3>>| host_vec(grads.get::<3>(p.id).expect("gradient"));
    let g5 = |p: &burn::module::Param<Tensor<5>>| host_vec(grads.get::<5>(p.id).expect("gradient"));
    let mut out = Vec::new();
    for s in &net.stages {
        out.push(g5(&s.conv_a.weight));
        out.push(g1(s.conv_a.bias.as_ref().unwrap()));
        out.push(g5(&s.conv_b.weight));
        out.push(g1(s.conv_b.bias.as_ref().unwrap()));
        out.push(g1(&s.norm.gamma));
        out.push(g1(&s.norm.beta));
    }
    for d in [&net.distance, &net.parts, &net.correspondence, &net.orientation] {
        for l in &d.layers {
            out.push(g3(&l.weight));
            out.push(g1(l.bias.as_ref().unwrap()));
        }
    }
    out
}

fn max_abs(v: &[f32]) -> f32 {
    v.iter().fold(0f32, |m, x| m.max(x.abs()))
}

#[test]
fn forward_gradients_and_running_stats_equal_burn_autodiff() {
    let config = NetConfig::tiny();
    let device = Device::flex().autodiff();
    device.seed(5);
    let net = HoiNet::new(&config, &device);
    let (b, n) = (2, 300);
    let batch = random_batch(&config, b, n, 3, &device);
    let weights = LossWeights::default();
    let clamp = config.distance_clamp;
    // burn: train-mode forward, loss, autodiff.
    let out = net.forward(batch.voxels.clone(), batch.points.clone());
    let (total, want) = loss(&out, &batch.targets, &weights, clamp);
    let bg = GradientsParams::from_grads(total.backward(), &net);
    let reference = burn_grads(&net, &bg);
    // The engine on the same batch.
    let mut engine = Engine::new(&net, &config);
    let got = engine.gradients(&HostBatch::from_batch(&batch), &weights, clamp);
    for (a, e) in [
        (got.total, want.total),
        (got.distance, want.distance),
        (got.parts, want.parts),
        (got.correspondence, want.correspondence),
        (got.orientation, want.orientation),
    ] {
        assert!((a - e).abs() <= 1e-4 * e.abs().max(1e-3), "loss {a} vs {e} ({got:?} / {want:?})");
    }
    // Outputs of the last sample.
    let [dist, parts, corr, orient] = engine.outputs();
    let p = config.num_parts;
    let last = |t: Vec<f32>, c: usize| -> Vec<f32> { t[(b - 1) * c * n..].to_vec() };
    let dh = last(host_vec(out.dist_human.clone()), 1);
    let dob = last(host_vec(out.dist_object.clone()), 1);
    let logits = last(host_vec(out.part_logits.clone()), p);
    let wcorr = last(host_vec(out.correspondence.clone()), 3);
    let worient = last(host_vec(out.orientation.clone()), 9);
    let close = |a: f32, e: f32, what: &str| {
        assert!((a - e).abs() <= 1e-4 * (e.abs() + 1e-2), "{what}: {a} vs {e}");
    };
    for i in 0..n {
        close(dist[i * 2], dh[i], "dist_human");
        close(dist[i * 2 + 1], dob[i], "dist_object");
        for k in 0..p {
            close(parts[i * p + k], logits[k * n + i], "part logits");
        }
        let l = &parts[i * p..(i + 1) * p];
        let mx = l.iter().copied().fold(f32::MIN, f32::max);
        let z: f32 = l.iter().map(|v| (v - mx).exp()).sum();
        for a in 0..3 {
            let c: f32 = (0..p).map(|k| corr[i * 3 * p + k * 3 + a] * (l[k] - mx).exp() / z).sum();
            close(c, wcorr[a * n + i], "correspondence");
        }
        for a in 0..9 {
            close(orient[i * 9 + a], worient[a * n + i], "orientation");
        }
    }
    // Every parameter's gradient.
    assert_eq!(reference.len(), engine.params.spans.len());
    for (t, want) in reference.iter().enumerate() {
        let (o, l) = engine.params.spans[t];
        let got = &engine.grads[o..o + l];
        assert_eq!(got.len(), want.len(), "tensor {t}");
        let scale = max_abs(want);
        assert!(scale > 0.0, "tensor {t} has a zero gradient");
        for (k, (a, e)) in got.iter().zip(want).enumerate() {
            assert!((a - e).abs() <= 1e-3 * scale, "tensor {t}[{k}]: {a} vs {e} (max {scale})");
        }
    }
    // Running statistics after one training-mode pass.
    for (s, stage) in net.stages.iter().enumerate() {
        let (m, v) = &engine.params.running[s];
        for (a, e) in m.iter().zip(host_vec(stage.norm.running_mean.value_sync())) {
            assert!((a - e).abs() <= 1e-5 * (1.0 + e.abs()), "stage {s} running mean {a} vs {e}");
        }
        for (a, e) in v.iter().zip(host_vec(stage.norm.running_var.value_sync())) {
            assert!((a - e).abs() <= 1e-5 * (1.0 + e.abs()), "stage {s} running var {a} vs {e}");
        }
    }
}

#[test]
fn adam_steps_equal_burn_adam() {
    use burn::optim::AdamConfig;
    let config = NetConfig::tiny();
    let device = Device::flex().autodiff();
    device.seed(9);
    let mut net = HoiNet::new(&config, &device);
    let mut engine = Engine::new(&net, &config);
    let mut optim = AdamConfig::new().init();
    let weights = LossWeights::default();
    for step in 0..3 {
        let batch = random_batch(&config, 1, 200, 20 + step, &device);
        let out = net.forward(batch.voxels.clone(), batch.points.clone());
        let (total, _) = loss(&out, &batch.targets, &weights, config.distance_clamp);
        let grads = GradientsParams::from_grads(total.backward(), &net);
        net = optim.step(1e-3, net, grads);
        engine.step(&HostBatch::from_batch(&batch), 1e-3, &weights, config.distance_clamp);
    }
    let want = params::from_net(&net);
    for (t, &(o, l)) in want.spans.iter().enumerate() {
        let (a, e) = (&engine.params.data[o..o + l], &want.data[o..o + l]);
        for (x, y) in a.iter().zip(e) {
            // Three steps of lr 1e-3 move a weight by up to 3e-3; the two paths agree far closer.
            assert!((x - y).abs() <= 2e-5, "tensor {t}: {x} vs {y}");
        }
    }
}

#[test]
fn gradients_match_finite_differences() {
    let config = NetConfig::tiny();
    let device = Device::flex();
    let net = HoiNet::new(&config, &device);
    let batch = HostBatch::from_batch(&random_batch(&config, 1, 120, 8, &device));
    let weights = LossWeights::default();
    let clamp = config.distance_clamp;
    let mut engine = Engine::new(&net, &config);
    engine.gradients(&batch, &weights, clamp);
    let analytic = engine.grads.clone();
    let ns = engine.shapes.stages.len();
    let picks = [
        Params::stage(0, 0),
        Params::stage(0, 4),
        Params::stage(2, 2),
        Params::stage(4, 1),
        Params::stage(4, 5),
        Params::layer(ns, 0, 0),
        Params::layer(ns, 1, 2),
        Params::layer(ns, 2, 1),
        Params::layer(ns, 3, 3) + 1,
    ];
    let mut checked = 0;
    for t in picks {
        let (o, l) = engine.params.spans[t];
        // The entry with the largest gradient of the tensor (a clear signal above f32 noise).
        let k = (0..l)
            .max_by(|&a, &b| analytic[o + a].abs().total_cmp(&analytic[o + b].abs()))
            .unwrap();
        let g = analytic[o + k];
        let base = engine.params.data[o + k];
        let h = 1e-2f32.max(base.abs() * 1e-2) * 0.1;
        let mut eval = |x: f32| {
            engine.params.data[o + k] = x;
            engine.gradients(&batch, &weights, clamp).total as f64
        };
        // Central differences at two step sizes: the f32 loss (~1e4) leaves a few ulps of
        // noise in a step of 1e-3, and a ReLU/L1 kink can fall inside a step of 3e-3; a correct
        // gradient matches at one of them (a wrong one at neither).
        let mut fds = Vec::new();
        for step in [h, 3.0 * h] {
            fds.push(((eval(base + step) - eval(base - step)) / (2.0 * step as f64)) as f32);
        }
        engine.params.data[o + k] = base;
        assert!(
            fds.iter().any(|fd| (fd - g).abs() <= 0.03 * g.abs().max(fd.abs()) + 1e-3),
            "tensor {t}[{k}]: finite differences {fds:?} vs analytic {g}"
        );
        checked += 1;
    }
    assert_eq!(checked, picks.len());
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let config = NetConfig::tiny();
    let device = Device::flex();
    let net = HoiNet::new(&config, &device);
    let batch = HostBatch::from_batch(&random_batch(&config, 2, 150, 4, &device));
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut e = Engine::new(&net, &config);
            e.step(&batch, 1e-3, &LossWeights::default(), config.distance_clamp);
            e.params.data.clone()
        })
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn sampling_and_scatter_are_adjoint() {
    // <sample(V), G> = <V, scatter(G)> for every level but the input.
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let dims = [[6usize, 6, 6], [6, 6, 6], [3, 3, 3]];
    let chans = [2usize, 3, 5];
    let mut vols: Vec<Volume> =
        dims.iter().zip(&chans).map(|(d, &c)| Volume::zeros(*d, c)).collect();
    for v in &mut vols {
        for x in 0..v.dims[0] {
            for y in 0..v.dims[1] {
                for z in 0..v.dims[2] {
                    let i = v.voxel([x, y, z]);
                    for c in 0..v.channels {
                        v.data[i * v.channels + c] = rng.random_range(-1.0f32..1.0);
                    }
                }
            }
        }
    }
    let pts: Vec<[f32; 3]> =
        (0..50).map(|_| std::array::from_fn(|_| rng.random_range(-1.2f32..1.2))).collect();
    let cols = decoder::columns(&chans);
    let f = cols[3];
    let offsets = displacement_offsets(0.3);
    let refs: Vec<&Volume> = vols.iter().collect();
    let mut feats = vec![0f32; pts.len() * f];
    decoder::sample(&refs, &cols, &offsets, &pts, &mut feats);
    let g: Vec<f32> =
        (0..pts.len() * (f - cols[1])).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    let mut grads: Vec<Volume> =
        vols[1..].iter().map(|v| Volume::zeros(v.dims, v.channels)).collect();
    let mut gr: Vec<&mut Volume> = grads.iter_mut().collect();
    decoder::scatter(&refs, &cols, &offsets, &pts, &g, &mut gr);
    let lhs: f64 = (0..pts.len())
        .flat_map(|i| (cols[1]..f).map(move |k| (i, k)))
        .map(|(i, k)| feats[i * f + k] as f64 * g[i * (f - cols[1]) + k - cols[1]] as f64)
        .sum();
    // Only interior voxels hold features (the border is zero), so the border of the
    // gradient does not enter the product.
    let rhs: f64 = vols[1..]
        .iter()
        .zip(&grads)
        .map(|(v, gv)| v.data.iter().zip(&gv.data).map(|(a, b)| *a as f64 * *b as f64).sum::<f64>())
        .sum();
    assert!((lhs - rhs).abs() < 1e-4 * lhs.abs().max(1.0), "{lhs} vs {rhs}");
    assert!(lhs.abs() > 0.1, "a trivial product");
}

#[test]
fn conv_input_and_weight_gradients_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for stride in [1usize, 2] {
        let (cin, cout) = (3usize, 4usize);
        let mut x = Volume::zeros([5, 4, 6], cin);
        for xx in 0..5 {
            for y in 0..4 {
                for z in 0..6 {
                    let i = x.voxel([xx, y, z]);
                    for c in 0..cin {
                        x.data[i * cin + c] = rng.random_range(-1.0f32..1.0);
                    }
                }
            }
        }
        let wm: Vec<f32> = (0..27 * cin * cout).map(|_| rng.random_range(-0.5f32..0.5)).collect();
        let bias: Vec<f32> = (0..cout).map(|_| rng.random_range(-0.1f32..0.1)).collect();
        let od = conv::out_dims(x.dims, stride);
        let mut r = Volume::zeros(od, cout);
        for v in r.data.iter_mut() {
            *v = rng.random_range(-1.0f32..1.0);
        }
        // L = Σ r · relu(conv(x)); the gradient of the pre-activation is r · [y > 0].
        let isa = Isa::detect();
        let value = |x: &Volume, wm: &[f32]| -> f64 {
            let p = Packed::new(27 * cin, cout, isa, |k, j| wm[k * cout + j]);
            let mut y = Volume::zeros(od, cout);
            conv::forward(x, &p, &bias, stride, &mut y);
            y.data.iter().zip(&r.data).map(|(a, b)| *a as f64 * *b as f64).sum()
        };
        let p = Packed::new(27 * cin, cout, isa, |k, j| wm[k * cout + j]);
        let mut y = Volume::zeros(od, cout);
        conv::forward(&x, &p, &bias, stride, &mut y);
        let mut dy = r.clone();
        conv::relu_mask(&y, &mut dy);
        let (mut dw, mut db) = (vec![0f32; wm.len()], vec![0f32; cout]);
        let mut dx = Volume::zeros(x.dims, cin);
        conv::backward(&x, &dy, &wm, stride, &mut dw, &mut db, Some(&mut dx), &mut Vec::new());
        let h = 1e-3f32;
        for k in [0usize, 17, 40, 77, 107] {
            let (mut wp, mut wn) = (wm.clone(), wm.clone());
            wp[k] += h;
            wn[k] -= h;
            let fd = ((value(&x, &wp) - value(&x, &wn)) / (2.0 * h as f64)) as f32;
            assert!(
                (fd - dw[k]).abs() < 2e-2 * (1.0 + fd.abs()),
                "s{stride} dW[{k}]: {fd} vs {}",
                dw[k]
            );
        }
        for p in [[0usize, 0, 0], [2, 1, 3], [4, 3, 5], [1, 2, 0]] {
            for c in 0..cin {
                let i = x.voxel(p) * cin + c;
                let (mut xp, mut xn) = (x.clone(), x.clone());
                xp.data[i] += h;
                xn.data[i] -= h;
                let fd = ((value(&xp, &wm) - value(&xn, &wm)) / (2.0 * h as f64)) as f32;
                assert!(
                    (fd - dx.data[i]).abs() < 2e-2 * (1.0 + fd.abs()),
                    "s{stride} dx{p:?}[{c}]: {fd} vs {}",
                    dx.data[i]
                );
            }
        }
        // Bias: the sum of the pre-activation gradient (its border is zero).
        let want: f32 = dy.data[..dy.padded_len()].iter().sum();
        let got: f32 = db.iter().sum();
        assert!((want - got).abs() < 1e-3 * (1.0 + want.abs()), "s{stride} bias {got} vs {want}");
    }
}
