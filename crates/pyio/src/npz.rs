//! `.npz` archives: a zip of `<key>.npy` entries, stored or deflated (`np.savez` /
//! `np.savez_compressed`). Object entries (a pickle after the npy header) are read too, e.g. the
//! single `arr_0` dict of BEHAVE's `<cat>_fit_contact.npz`.

use std::collections::BTreeMap;
use std::io::{Cursor, Read, Seek, Write};
use std::path::Path;

use crate::array::NdArray;
use crate::error::{Error, Result};

/// Largest single entry this reader inflates (256 MiB; SMPL-X's largest array, `posedirs`, is
/// about 120 MB), a guard against zip bombs. Checked against the entry's declared size before
/// anything is inflated, and again while inflating (a lying header cannot get past it).
pub const MAX_ENTRY_BYTES: u64 = 1 << 28;

/// Most bytes one [`NpzReader`] inflates over all entries of its archive (512 MiB), so
/// many entries just under [`MAX_ENTRY_BYTES`] cannot add up to an abort either.
pub const MAX_TOTAL_BYTES: u64 = 1 << 29;

/// Highest inflated/compressed size ratio accepted for a deflated entry. Deflate cannot exceed
/// about 1032:1; a header that claims more is corrupt or a bomb, refused before inflating.
pub const MAX_DEFLATE_RATIO: u64 = 1032;

trait ReadSeek: Read + Seek {}
impl<T: Read + Seek> ReadSeek for T {}

/// Lazy access to the arrays of an `.npz`: list the keys, read only the ones needed (useful
/// when some entries, such as SMPL-X's object arrays, are not wanted).
pub struct NpzReader {
    archive: zip::ZipArchive<Box<dyn ReadSeek>>,
    name: String,
    /// Bytes inflated so far by this reader, over its lifetime (at most [`MAX_TOTAL_BYTES`]).
    inflated: u64,
}

impl std::fmt::Debug for NpzReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NpzReader").field("name", &self.name).finish()
    }
}

impl NpzReader {
    /// Opens the `.npz` file at `path` (errors name the path).
    pub fn open(path: impl AsRef<Path>) -> Result<NpzReader> {
        let path = path.as_ref();
        let file = std::fs::File::open(path)
            .map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
        let reader: Box<dyn ReadSeek> = Box::new(std::io::BufReader::new(file));
        NpzReader::from_reader(reader, path.display().to_string())
    }

    /// Reads an in-memory `.npz`; `name` is used in error messages.
    pub fn from_bytes(bytes: Vec<u8>, name: &str) -> Result<NpzReader> {
        NpzReader::from_reader(Box::new(Cursor::new(bytes)), name.to_string())
    }

    fn from_reader(reader: Box<dyn ReadSeek>, name: String) -> Result<NpzReader> {
        let archive = zip::ZipArchive::new(reader)
            .map_err(|e| Error::Zip(e.to_string()).context(name.clone()))?;
        Ok(NpzReader { archive, name, inflated: 0 })
    }

    /// The array keys, in archive order (entry names without `.npy`).
    pub fn keys(&self) -> Vec<String> {
        self.archive.file_names().map(|n| n.strip_suffix(".npy").unwrap_or(n).to_string()).collect()
    }

    /// True when the archive holds `key`.
    pub fn contains(&self, key: &str) -> bool {
        self.archive.index_for_name(&format!("{key}.npy")).is_some()
            || self.archive.index_for_name(key).is_some()
    }

    /// Reads the array `key`; errors name the archive and the key.
    pub fn read(&mut self, key: &str) -> Result<NdArray> {
        let name = self.name.clone();
        let ctx = || format!("{name}: key `{key}`");
        let index = self
            .archive
            .index_for_name(&format!("{key}.npy"))
            .or_else(|| self.archive.index_for_name(key));
        let Some(index) = index else {
            return Err(Error::Format("missing".into()).context(ctx()));
        };
        let bytes = self.entry_bytes(index).map_err(|e| e.context(ctx()))?;
        crate::npy::from_bytes(&bytes).map_err(|e| e.context(ctx()))
    }

    /// The raw (inflated) bytes of entry `key` (`key.npy` or `key`), with the same size, ratio
    /// and total limits as [`NpzReader::read`]; for callers that decode entries themselves.
    pub fn read_raw(&mut self, key: &str) -> Result<Vec<u8>> {
        let name = self.name.clone();
        let ctx = || format!("{name}: key `{key}`");
        let index = self
            .archive
            .index_for_name(&format!("{key}.npy"))
            .or_else(|| self.archive.index_for_name(key));
        let Some(index) = index else {
            return Err(Error::Format("missing".into()).context(ctx()));
        };
        self.entry_bytes(index).map_err(|e| e.context(ctx()))
    }

    fn entry_bytes(&mut self, index: usize) -> Result<Vec<u8>> {
        let entry = self.archive.by_index(index).map_err(|e| Error::Zip(e.to_string()))?;
        let declared = entry.size();
        let compressed = entry.compressed_size();
        if declared > MAX_ENTRY_BYTES {
            return Err(Error::Zip(format!(
                "entry declares {declared} bytes, over the limit of {MAX_ENTRY_BYTES}"
            )));
        }
        let stored = entry.compression() == zip::CompressionMethod::Stored;
        if (stored && declared != compressed)
            || (!stored && declared > compressed.saturating_mul(MAX_DEFLATE_RATIO) + 1024)
        {
            return Err(Error::Zip(format!(
                "entry declares {declared} bytes from {compressed} compressed bytes: \
                 corrupt header or zip bomb"
            )));
        }
        if self.inflated + declared > MAX_TOTAL_BYTES {
            return Err(Error::Zip(format!(
                "archive inflates to more than {MAX_TOTAL_BYTES} bytes in all: refused"
            )));
        }
        let mut bytes = Vec::with_capacity(declared.min(1 << 26) as usize);
        entry
            .take(declared + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| Error::Zip(format!("cannot inflate entry: {e}")))?;
        if bytes.len() as u64 != declared {
            return Err(Error::Zip(format!(
                "entry holds {} bytes, its header says {declared}",
                bytes.len()
            )));
        }
        self.inflated += declared;
        Ok(bytes)
    }

    /// Reads every array.
    pub fn read_all(&mut self) -> Result<BTreeMap<String, NdArray>> {
        let mut out = BTreeMap::new();
        for key in self.keys() {
            let a = self.read(&key)?;
            out.insert(key, a);
        }
        Ok(out)
    }
}

/// Reads every array of the `.npz` at `path`. Errors name the file and the key.
pub fn read(path: impl AsRef<Path>) -> Result<BTreeMap<String, NdArray>> {
    NpzReader::open(path)?.read_all()
}

/// Reads every array of an in-memory `.npz`.
pub fn read_bytes(bytes: &[u8]) -> Result<BTreeMap<String, NdArray>> {
    NpzReader::from_bytes(bytes.to_vec(), "<npz bytes>")?.read_all()
}

/// Serialises arrays as an `.npz` (entries `<key>.npy`; deflated, level 1, when `compressed`).
pub fn to_bytes(items: &[(&str, &NdArray)], compressed: bool) -> Result<Vec<u8>> {
    let method =
        if compressed { zip::CompressionMethod::Deflated } else { zip::CompressionMethod::Stored };
    let zerr = |e: zip::result::ZipError| Error::Zip(e.to_string());
    let mut zw = zip::ZipWriter::new(Cursor::new(Vec::new()));
    for (key, array) in items {
        let npy = crate::npy::to_bytes(array).map_err(|e| e.context(format!("key `{key}`")))?;
        // Level 1: float payloads barely compress at any level, and it is several times faster.
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(method)
            .compression_level(compressed.then_some(1))
            .large_file(npy.len() as u64 >= u32::MAX as u64);
        zw.start_file(format!("{key}.npy"), options).map_err(zerr)?;
        zw.write_all(&npy).map_err(|e| Error::Zip(e.to_string()))?;
    }
    Ok(zw.finish().map_err(zerr)?.into_inner())
}

/// Writes arrays to `path` as an `.npz`, atomically (temporary file + rename).
pub fn write(path: impl AsRef<Path>, items: &[(&str, &NdArray)], compressed: bool) -> Result<()> {
    let path = path.as_ref();
    let bytes = to_bytes(items, compressed).map_err(|e| e.context(path.display().to_string()))?;
    behave_jobs::atomic_write(path, &bytes).map_err(|e| Error::Format(e.to_string()))
}
