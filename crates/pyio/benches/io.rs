//! Medians for reading/writing an SMPL-sized model (6890 vertices, 207 pose correctives) as a
//! protocol-2 pickle and as an npz. Run: `cargo bench -p behave-pyio --bench io`.

use behave_geom::timing::median_secs;
use behave_pyio::{NdArray, npz, pickle};

fn main() {
    let nv = 6890;
    let fill = |n: usize| -> Vec<f64> { (0..n).map(|i| (i as f64 * 0.37).sin()).collect() };
    let arrays = [
        ("v_template", NdArray::from_f64(&[nv, 3], fill(nv * 3)).unwrap()),
        ("shapedirs", NdArray::from_f64(&[nv, 3, 10], fill(nv * 30)).unwrap()),
        ("posedirs", NdArray::from_f64(&[nv, 3, 207], fill(nv * 3 * 207)).unwrap()),
        ("J_regressor", NdArray::from_f64(&[24, nv], fill(24 * nv)).unwrap()),
        ("weights", NdArray::from_f64(&[nv, 24], fill(nv * 24)).unwrap()),
        (
            "f",
            NdArray::from_u32(
                &[13776, 3],
                (0..13776 * 3).map(|i| i % nv as u32).collect::<Vec<u32>>(),
            )
            .unwrap(),
        ),
    ];
    let items: Vec<(&str, &NdArray)> = arrays.iter().map(|(k, a)| (*k, a)).collect();
    let mb = arrays.iter().map(|(_, a)| a.len() * a.dtype().itemsize()).sum::<usize>() as f64 / 1e6;

    let pkl = pickle::dump_arrays(&items).unwrap();
    let t = median_secs(5, || {
        std::hint::black_box(pickle::dump_arrays(&items).unwrap());
    });
    println!("pickle::dump_arrays SMPL-sized ({mb:.1} MB of arrays): {:.1} ms", t * 1e3);
    let t = median_secs(5, || {
        std::hint::black_box(pickle::load(&pkl).unwrap());
    });
    println!(
        "pickle::load SMPL-sized ({:.1} MB pickle): {:.1} ms",
        pkl.len() as f64 / 1e6,
        t * 1e3
    );

    for compressed in [false, true] {
        let bytes = npz::to_bytes(&items, compressed).unwrap();
        let t = median_secs(3, || {
            std::hint::black_box(npz::to_bytes(&items, compressed).unwrap());
        });
        println!("npz::to_bytes compressed={compressed}: {:.1} ms", t * 1e3);
        let t = median_secs(3, || {
            std::hint::black_box(npz::read_bytes(&bytes).unwrap());
        });
        println!(
            "npz::read_bytes compressed={compressed} ({:.1} MB): {:.1} ms",
            bytes.len() as f64 / 1e6,
            t * 1e3
        );
    }
}
