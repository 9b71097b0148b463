//! Saving and loading network weights (burn-store `.bpk` files plus a JSON sidecar with the
//! configuration, so a file from another configuration is refused with a clear error).

use std::path::{Path, PathBuf};

use burn::prelude::*;
use burn::store::{BurnpackStore, ModuleSnapshot};

use crate::config::NetConfig;
use crate::error::{NetError, Result};
use crate::model::HoiNet;

/// Key of the sidecar holding the weights file's checksum ([`behave_jobs::fnv1a_hex`] of the
/// `.bpk` bytes), verified on load so a damaged or swapped weights file is refused.
pub const CHECKSUM_KEY: &str = "weights_checksum";

/// The sidecar holding the configuration of a weights file: `model.bpk` → `model.json`.
pub fn sidecar(path: &Path) -> PathBuf {
    path.with_extension("json")
}

/// Writes `net` to `path` (burnpack) and its configuration to the sidecar, both atomically.
/// The saved network is the inference-mode snapshot (`valid()`), with up-to-date running statistics.
pub fn save(net: &HoiNet, config: &NetConfig, path: &Path) -> Result<()> {
    let io = |msg: String| NetError::Io { path: path.to_path_buf(), msg };
    let tmp = path.with_extension(format!("bpk.{}.tmp", std::process::id()));
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| io(e.to_string()))?;
    }
    let mut store = BurnpackStore::from_file(&tmp)
        .auto_extension(false)
        .overwrite(true)
        .metadata("behave_config", config.name.clone());
    // `valid()` folds pending BatchNorm running-statistics updates into the stored values (a
    // plain `save_into` would write statistics one update old).
    net.valid().save_into(&mut store).map_err(|e| io(format!("cannot save weights: {e:?}")))?;
    std::fs::rename(&tmp, path).map_err(|e| io(e.to_string()))?;
    let bytes = std::fs::read(path).map_err(|e| io(e.to_string()))?;
    let mut side = serde_json::to_value(config).map_err(|e| io(e.to_string()))?;
    if let Some(obj) = side.as_object_mut() {
        obj.insert(CHECKSUM_KEY.into(), behave_jobs::fnv1a_hex(&bytes).into());
    }
    let json = serde_json::to_vec_pretty(&side).map_err(|e| io(e.to_string()))?;
    behave_jobs::atomic_write(&sidecar(path), &json).map_err(|e| io(e.to_string()))?;
    Ok(())
}

/// Reads the configuration stored beside a weights file.
pub fn read_config(path: &Path) -> Result<NetConfig> {
    Ok(read_sidecar(path)?.0)
}

/// Reads the sidecar: the configuration and the recorded checksum (`None` in sidecars written
/// before checksums were recorded).
pub fn read_sidecar(path: &Path) -> Result<(NetConfig, Option<String>)> {
    let side = sidecar(path);
    let bytes = std::fs::read(&side).map_err(|e| NetError::Weights {
        path: side.clone(),
        msg: format!("cannot read the configuration sidecar: {e}"),
    })?;
    let bad = |e: serde_json::Error| NetError::Weights {
        path: side.clone(),
        msg: format!("bad configuration: {e}"),
    };
    let value: serde_json::Value = serde_json::from_slice(&bytes).map_err(bad)?;
    let checksum = match value.get(CHECKSUM_KEY) {
        None => None,
        Some(serde_json::Value::String(s)) => Some(s.clone()),
        Some(other) => {
            return Err(NetError::Weights {
                path: side.clone(),
                msg: format!("field `{CHECKSUM_KEY}` is not a string: {other}"),
            });
        }
    };
    Ok((serde_json::from_value(value).map_err(bad)?, checksum))
}

/// Checks `bytes` (a weights file's content) against the sidecar's checksum.
pub fn verify(path: &Path, bytes: &[u8], checksum: Option<&str>) -> Result<()> {
    match checksum {
        Some(want) => {
            let got = behave_jobs::fnv1a_hex(bytes);
            if got != want {
                return Err(NetError::Weights {
                    path: path.to_path_buf(),
                    msg: format!(
                        "checksum {got} differs from {want} recorded in {} (field \
                         `{CHECKSUM_KEY}`): the weights file is damaged or not the one the \
                         sidecar describes",
                        sidecar(path).display()
                    ),
                });
            }
        }
        None => tracing::warn!(
            "{}: no `{CHECKSUM_KEY}` in the sidecar (written by an older version); the weights \
             are not verified",
            sidecar(path).display()
        ),
    }
    Ok(())
}

/// Loads a network from `path`; `expected`, when given, must match the stored configuration.
pub fn load(
    path: &Path,
    expected: Option<&NetConfig>,
    device: &Device,
) -> Result<(HoiNet, NetConfig)> {
    let (config, checksum) = read_sidecar(path)?;
    if let Some(want) = expected
        && want != &config
    {
        return Err(NetError::Weights {
            path: path.to_path_buf(),
            msg: format!(
                "weights are for configuration `{}` (resolution {}), not `{}` (resolution {})",
                config.name, config.resolution, want.name, want.resolution
            ),
        });
    }
    let bytes = std::fs::read(path)
        .map_err(|e| NetError::Weights { path: path.to_path_buf(), msg: e.to_string() })?;
    verify(path, &bytes, checksum.as_deref())?;
    let net = from_bytes(bytes, &config, device)
        .map_err(|msg| NetError::Weights { path: path.to_path_buf(), msg })?;
    Ok((net, config))
}

/// Builds a network of `config` and fills it from burnpack bytes; every tensor must be present
/// with the right shape.
pub fn from_bytes(
    bytes: Vec<u8>,
    config: &NetConfig,
    device: &Device,
) -> std::result::Result<HoiNet, String> {
    let mut net = HoiNet::new(config, device);
    let mut store = BurnpackStore::from_bytes(Some(burn::tensor::Bytes::from_bytes_vec(bytes)));
    let result = net
        .load_from(&mut store)
        .map_err(|e| format!("not a weights file of this network: {e:?}"))?;
    if !result.errors.is_empty() || !result.missing.is_empty() {
        return Err(format!(
            "weights do not fit configuration `{}`: {} missing tensors, {} errors (first: {:?})",
            config.name,
            result.missing.len(),
            result.errors.len(),
            result.errors.first()
        ));
    }
    Ok(net)
}
