//! The shipped `lite` weights, embedded in the binary so `behave track --method behave` and
//! `behave demo` work out of the box from any directory. How they were trained (data, commands,
//! seed, epochs, wall time) and how well they do is in `MODEL_CARD.md` at the repository root.

use burn::prelude::*;

use crate::config::NetConfig;
use crate::error::{NetError, Result};
use crate::predict::Predictor;
use crate::weights;

/// The embedded burnpack weights (`crates/net/assets/lite.bpk`).
static WEIGHTS: &[u8] = include_bytes!("../assets/lite.bpk");
/// The embedded configuration sidecar (`crates/net/assets/lite.json`).
static CONFIG: &str = include_str!("../assets/lite.json");

/// The configuration the shipped weights were trained with.
pub fn config() -> Result<NetConfig> {
    serde_json::from_str(CONFIG).map_err(|e| NetError::Weights {
        path: "crates/net/assets/lite.json (embedded)".into(),
        msg: format!("bad configuration: {e}"),
    })
}

/// A [`Predictor`] with the shipped weights, on the CPU (`flex`) backend.
pub fn predictor() -> Result<Predictor> {
    let config = config()?;
    let want = serde_json::from_str::<serde_json::Value>(CONFIG)
        .ok()
        .and_then(|v| v.get(weights::CHECKSUM_KEY)?.as_str().map(str::to_string));
    weights::verify(
        std::path::Path::new("crates/net/assets/lite.bpk (embedded)"),
        WEIGHTS,
        want.as_deref(),
    )?;
    let net = weights::from_bytes(WEIGHTS.to_vec(), &config, &Device::flex()).map_err(|msg| {
        NetError::Weights { path: "crates/net/assets/lite.bpk (embedded)".into(), msg }
    })?;
    Ok(Predictor::new(&net, config))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_weights_load_and_are_lite() {
        let p = predictor().unwrap();
        let lite = NetConfig { input_frame: crate::InputFrame::HumanObject, ..NetConfig::lite() };
        assert_eq!(p.config(), &lite);
    }
}
