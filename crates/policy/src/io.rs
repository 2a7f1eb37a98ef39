//! Policy and checkpoint files: the [safetensors] layout, written by hand.
//!
//! ```text
//! [u64 LE: N = header length][N bytes: JSON header, space-padded to 8-byte alignment][data]
//! header = { "__metadata__": { "<key>": "<string>", … },
//!            "<tensor name>": { "dtype": "F32"|"F64"|"U8", "shape": [..],
//!                               "data_offsets": [begin, end] }, … }
//! ```
//! Offsets are relative to the start of the data block; tensors are little-endian, row-major,
//! stored contiguously in name order. Any safetensors reader (`safetensors.numpy.load_file`) or
//! twenty lines of numpy can open the file without Rust; see `docs/LEARNING.md`.
//!
//! A **policy file** (format `lunar_cat.policy`, version [`POLICY_FORMAT_VERSION`]) holds:
//! * `actor.{2l}.weight` (F32 `[out, in]`) and `actor.{2l}.bias` (F32 `[out]`) for linear layer
//!   `l`, named like rsl_rl's `nn.Sequential` (ELUs sit at the odd indices), same for `critic.*`;
//! * `log_std` (F32 `[action_dim]`), the Gaussian's state-independent log standard deviation;
//! * `obs_norm.mean`, `obs_norm.var` (F64 `[obs_dim]`), `obs_norm.count` (F64 `[1]`);
//! * metadata `format`, `format_version`, `config` (JSON [`ActorCriticConfig`]),
//!   `obs_norm` (JSON `{"clip": f32, "eps": f32}`);
//! * optionally (version 2) `mirror.{observation,action}.{source,sign}` (F32 `[obs_dim]`,
//!   `[action_dim]`): the policy is then run averaged with its mirror image
//!   ([`crate::mirror`]).
//!
//! Files are written atomically: a temporary file in the same directory, `fsync`, `rename`,
//! then `fsync` of the directory, so a crash never leaves a half-written policy behind.
//!
//! [safetensors]: https://huggingface.co/docs/safetensors

use crate::{ActorCritic, ActorCriticConfig, RunningNorm};
use std::collections::BTreeMap;
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Value of the `format` metadata key of a policy file.
pub const POLICY_FORMAT: &str = "lunar_cat.policy";
/// Newest policy file layout this crate reads and writes. Version 2 adds an optional mirror
/// ([`crate::PolicyMirror`]); a file without one is written as version 1
/// ([`PLAIN_POLICY_FORMAT_VERSION`]), which every build reads.
pub const POLICY_FORMAT_VERSION: u32 = 2;
/// Version of a policy file without a mirror.
pub const PLAIN_POLICY_FORMAT_VERSION: u32 = 1;
/// Largest header accepted (guards against reading garbage as a huge length).
const MAX_HEADER: u64 = 100 << 20;

/// Why a file could not be written or read.
#[derive(Debug)]
pub enum FileError {
    /// The OS refused (missing file, permissions, disk full …).
    Io {
        /// File involved.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The bytes are not a valid file of this format (truncated, bad header, bad offsets …).
    Corrupt(String),
    /// A valid file that does not fit what the caller expected (other network shape, other
    /// format, missing tensor …).
    Mismatch(String),
}

impl FileError {
    /// The same error with `path` in front of its message (I/O errors name theirs already).
    pub fn at(self, path: &Path) -> Self {
        match self {
            FileError::Mismatch(s) => FileError::Mismatch(format!("{}: {s}", path.display())),
            FileError::Corrupt(s) => FileError::Corrupt(format!("{}: {s}", path.display())),
            other => other,
        }
    }
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FileError::Io { path, source } => write!(f, "{}: {}", path.display(), source),
            FileError::Corrupt(s) => write!(f, "corrupt file: {s}"),
            FileError::Mismatch(s) => write!(f, "file does not match: {s}"),
        }
    }
}

impl std::error::Error for FileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            FileError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Element type of a stored tensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    /// 32-bit float.
    F32,
    /// 64-bit float.
    F64,
    /// Raw bytes (opaque state blobs).
    U8,
}

impl Dtype {
    fn size(self) -> usize {
        match self {
            Dtype::F32 => 4,
            Dtype::F64 => 8,
            Dtype::U8 => 1,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Dtype::F32 => "F32",
            Dtype::F64 => "F64",
            Dtype::U8 => "U8",
        }
    }
    fn parse(s: &str) -> Option<Self> {
        match s {
            "F32" => Some(Dtype::F32),
            "F64" => Some(Dtype::F64),
            "U8" => Some(Dtype::U8),
            _ => None,
        }
    }
}

/// One stored tensor: dtype, shape and little-endian bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Tensor {
    /// Element type.
    pub dtype: Dtype,
    /// Shape (row-major).
    pub shape: Vec<usize>,
    /// Raw little-endian data, `shape.product() * dtype size` bytes.
    pub data: Vec<u8>,
}

impl Tensor {
    /// F32 tensor from values.
    pub fn from_f32(shape: &[usize], v: &[f32]) -> Self {
        assert_eq!(shape.iter().product::<usize>(), v.len());
        Tensor {
            dtype: Dtype::F32,
            shape: shape.to_vec(),
            data: v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }
    /// F64 tensor from values.
    pub fn from_f64(shape: &[usize], v: &[f64]) -> Self {
        assert_eq!(shape.iter().product::<usize>(), v.len());
        Tensor {
            dtype: Dtype::F64,
            shape: shape.to_vec(),
            data: v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }
    /// U8 tensor (1-D) from bytes.
    pub fn from_u8(v: &[u8]) -> Self {
        Tensor {
            dtype: Dtype::U8,
            shape: vec![v.len()],
            data: v.to_vec(),
        }
    }
}

/// An in-memory safetensors file: named tensors plus string metadata.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SafeTensors {
    /// `__metadata__` entries.
    pub metadata: BTreeMap<String, String>,
    /// Tensors by name.
    pub tensors: BTreeMap<String, Tensor>,
}

impl SafeTensors {
    /// Empty file.
    pub fn new() -> Self {
        Self::default()
    }
    /// Adds or replaces a tensor.
    pub fn insert(&mut self, name: &str, t: Tensor) {
        self.tensors.insert(name.to_string(), t);
    }
    /// Serialises to bytes (header padded with spaces to a multiple of 8).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut header = serde_json::Map::new();
        if !self.metadata.is_empty() {
            let md: serde_json::Map<String, serde_json::Value> = self
                .metadata
                .iter()
                .map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone())))
                .collect();
            header.insert("__metadata__".into(), serde_json::Value::Object(md));
        }
        let mut off = 0usize;
        for (name, t) in &self.tensors {
            let end = off + t.data.len();
            header.insert(
                name.clone(),
                serde_json::json!({"dtype": t.dtype.name(), "shape": t.shape, "data_offsets": [off, end]}),
            );
            off = end;
        }
        let mut h = serde_json::to_vec(&serde_json::Value::Object(header)).expect("json");
        while !h.len().is_multiple_of(8) {
            h.push(b' ');
        }
        let mut out = Vec::with_capacity(8 + h.len() + off);
        out.extend_from_slice(&(h.len() as u64).to_le_bytes());
        out.extend_from_slice(&h);
        for t in self.tensors.values() {
            out.extend_from_slice(&t.data);
        }
        out
    }

    /// Parses bytes, validating header, dtypes, shapes and offsets.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, FileError> {
        let bad = |s: String| FileError::Corrupt(s);
        if bytes.len() < 8 {
            return Err(bad(format!(
                "{} bytes, shorter than the 8-byte header length",
                bytes.len()
            )));
        }
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap());
        if n > MAX_HEADER || 8 + n > bytes.len() as u64 {
            return Err(bad(format!(
                "header length {n} does not fit in a {}-byte file",
                bytes.len()
            )));
        }
        let n = n as usize;
        let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n])
            .map_err(|e| bad(format!("header is not JSON: {e}")))?;
        let obj = header
            .as_object()
            .ok_or_else(|| bad("header is not a JSON object".into()))?;
        let data = &bytes[8 + n..];
        let mut out = SafeTensors::new();
        let mut spans = Vec::new();
        for (name, v) in obj {
            if name == "__metadata__" {
                let md = v
                    .as_object()
                    .ok_or_else(|| bad("__metadata__ is not an object".into()))?;
                for (k, val) in md {
                    let s = val
                        .as_str()
                        .ok_or_else(|| bad(format!("metadata {k} is not a string")))?;
                    out.metadata.insert(k.clone(), s.to_string());
                }
                continue;
            }
            let dtype = v["dtype"]
                .as_str()
                .and_then(Dtype::parse)
                .ok_or_else(|| bad(format!("tensor {name}: missing or unsupported dtype")))?;
            let shape: Vec<usize> = v["shape"]
                .as_array()
                .and_then(|a| a.iter().map(|x| x.as_u64().map(|u| u as usize)).collect())
                .ok_or_else(|| bad(format!("tensor {name}: bad shape")))?;
            let offs: Vec<usize> = v["data_offsets"]
                .as_array()
                .and_then(|a| a.iter().map(|x| x.as_u64().map(|u| u as usize)).collect())
                .filter(|o: &Vec<usize>| o.len() == 2)
                .ok_or_else(|| bad(format!("tensor {name}: bad data_offsets")))?;
            let (b, e) = (offs[0], offs[1]);
            let want = shape.iter().product::<usize>() * dtype.size();
            if e < b || e > data.len() || e - b != want {
                return Err(bad(format!(
                    "tensor {name}: offsets [{b}, {e}] do not hold {want} bytes within {} data bytes",
                    data.len()
                )));
            }
            spans.push((b, e));
            out.tensors.insert(
                name.clone(),
                Tensor {
                    dtype,
                    shape,
                    data: data[b..e].to_vec(),
                },
            );
        }
        spans.sort_unstable();
        let mut pos = 0;
        for (b, e) in spans {
            if b != pos {
                return Err(bad(format!(
                    "tensor data overlaps or has a gap at byte {pos}"
                )));
            }
            pos = e;
        }
        if pos != data.len() {
            return Err(bad(format!(
                "{} trailing bytes after the last tensor",
                data.len() - pos
            )));
        }
        Ok(out)
    }

    /// Writes atomically (temp file in the same directory, fsync, rename, fsync directory).
    pub fn write_atomic(&self, path: &Path) -> Result<(), FileError> {
        write_atomic(path, &self.to_bytes())
    }

    /// Reads and validates a file.
    pub fn read(path: &Path) -> Result<Self, FileError> {
        let bytes = std::fs::read(path).map_err(|source| FileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes).map_err(|e| e.at(path))
    }

    /// Fetches a tensor of the given dtype, checking the shape if `shape` is given.
    pub fn get(
        &self,
        name: &str,
        dtype: Dtype,
        shape: Option<&[usize]>,
    ) -> Result<&Tensor, FileError> {
        let t = self
            .tensors
            .get(name)
            .ok_or_else(|| FileError::Mismatch(format!("missing tensor `{name}`")))?;
        if t.dtype != dtype {
            return Err(FileError::Mismatch(format!(
                "tensor `{name}` is {:?}, expected {:?}",
                t.dtype, dtype
            )));
        }
        if let Some(s) = shape {
            if t.shape != s {
                return Err(FileError::Mismatch(format!(
                    "tensor `{name}` has shape {:?}, expected {:?}",
                    t.shape, s
                )));
            }
        }
        Ok(t)
    }
    /// F32 tensor values.
    pub fn get_f32(&self, name: &str, shape: Option<&[usize]>) -> Result<Vec<f32>, FileError> {
        let t = self.get(name, Dtype::F32, shape)?;
        Ok(t.data
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect())
    }
    /// F64 tensor values.
    pub fn get_f64(&self, name: &str, shape: Option<&[usize]>) -> Result<Vec<f64>, FileError> {
        let t = self.get(name, Dtype::F64, shape)?;
        Ok(t.data
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect())
    }
    /// Raw bytes of a U8 tensor.
    pub fn get_u8(&self, name: &str) -> Result<&[u8], FileError> {
        Ok(&self.get(name, Dtype::U8, None)?.data)
    }
    /// A metadata string.
    pub fn meta(&self, key: &str) -> Result<&str, FileError> {
        self.metadata
            .get(key)
            .map(|s| s.as_str())
            .ok_or_else(|| FileError::Mismatch(format!("missing metadata `{key}`")))
    }
}

/// Writes `bytes` to `path` atomically: same-directory temp file, fsync, rename, fsync dir.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    fn io(p: &Path) -> impl Fn(std::io::Error) -> FileError + '_ {
        move |source| FileError::Io {
            path: p.to_path_buf(),
            source,
        }
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let fname = path.file_name().ok_or_else(|| FileError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "no file name"),
    })?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        fname.to_string_lossy(),
        std::process::id()
    ));
    {
        let mut f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        f.write_all(bytes).map_err(io(&tmp))?;
        f.sync_all().map_err(io(&tmp))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        FileError::Io {
            path: path.to_path_buf(),
            source: e,
        }
    })?;
    if let Ok(d) = std::fs::File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

fn layer_name(prefix: &str, l: usize, what: &str) -> String {
    format!("{prefix}.{}.{what}", 2 * l)
}

/// Builds the policy-file tensors and metadata for `ac` and `norm` (callers may add more, as
/// the trainer's checkpoints do).
pub fn policy_to_safetensors(ac: &ActorCritic<f32>, norm: &RunningNorm) -> SafeTensors {
    let mut st = SafeTensors::new();
    st.metadata.insert("format".into(), POLICY_FORMAT.into());
    st.metadata.insert(
        "format_version".into(),
        PLAIN_POLICY_FORMAT_VERSION.to_string(),
    );
    st.metadata
        .insert("config".into(), serde_json::to_string(ac.config()).unwrap());
    st.metadata.insert(
        "obs_norm".into(),
        serde_json::json!({"clip": norm.clip(), "eps": norm.eps()}).to_string(),
    );
    for (prefix, mlp, params) in [
        ("actor", ac.actor(), ac.actor_params()),
        ("critic", ac.critic(), ac.critic_params()),
    ] {
        for l in 0..mlp.num_layers() {
            let (w, b) = mlp.layer_offsets(l);
            let (din, dout) = (mlp.sizes()[l], mlp.sizes()[l + 1]);
            st.insert(
                &layer_name(prefix, l, "weight"),
                Tensor::from_f32(&[dout, din], &params[w..b]),
            );
            st.insert(
                &layer_name(prefix, l, "bias"),
                Tensor::from_f32(&[dout], &params[b..b + dout]),
            );
        }
    }
    st.insert(
        "log_std",
        Tensor::from_f32(&[ac.config().action_dim], ac.log_std()),
    );
    let d = norm.dim();
    st.insert("obs_norm.mean", Tensor::from_f64(&[d], norm.mean()));
    st.insert("obs_norm.var", Tensor::from_f64(&[d], norm.var()));
    st.insert("obs_norm.count", Tensor::from_f64(&[1], &[norm.count()]));
    st
}

/// Rebuilds the network and normaliser from a policy file's tensors, checking format, version
/// and every shape. If `expect` is given, the stored config must equal it. A version-2 file's
/// mirror is not part of the network: [`crate::InferencePolicy::from_safetensors`] reads both.
pub fn policy_from_safetensors(
    st: &SafeTensors,
    expect: Option<&ActorCriticConfig>,
) -> Result<(ActorCritic<f32>, RunningNorm), FileError> {
    let fmt = st.meta("format")?;
    if fmt != POLICY_FORMAT {
        return Err(FileError::Mismatch(format!(
            "format is `{fmt}`, expected `{POLICY_FORMAT}`"
        )));
    }
    let ver = st.meta("format_version")?;
    if !(PLAIN_POLICY_FORMAT_VERSION..=POLICY_FORMAT_VERSION).any(|v| v.to_string() == ver) {
        return Err(FileError::Mismatch(format!(
            "format_version {ver} is not supported (this build reads \
             {PLAIN_POLICY_FORMAT_VERSION} to {POLICY_FORMAT_VERSION})"
        )));
    }
    let cfg: ActorCriticConfig = serde_json::from_str(st.meta("config")?)
        .map_err(|e| FileError::Corrupt(format!("config metadata: {e}")))?;
    if let Some(e) = expect {
        if e != &cfg {
            return Err(FileError::Mismatch(format!(
                "network config in file {cfg:?} differs from expected {e:?}"
            )));
        }
    }
    if cfg.obs_dim == 0
        || cfg.action_dim == 0
        || cfg.actor_hidden.contains(&0)
        || cfg.critic_hidden.contains(&0)
    {
        return Err(FileError::Corrupt(format!(
            "invalid network config {cfg:?}"
        )));
    }
    let mut ac = ActorCritic::<f32>::zeros(cfg.clone());
    let (ls, co) = (ac.log_std_offset(), ac.critic_offset());
    for (prefix, mlp, base) in [
        ("actor", ac.actor().clone(), 0usize),
        ("critic", ac.critic().clone(), co),
    ] {
        for l in 0..mlp.num_layers() {
            let (w, b) = mlp.layer_offsets(l);
            let (din, dout) = (mlp.sizes()[l], mlp.sizes()[l + 1]);
            let wv = st.get_f32(&layer_name(prefix, l, "weight"), Some(&[dout, din]))?;
            let bv = st.get_f32(&layer_name(prefix, l, "bias"), Some(&[dout]))?;
            ac.params[base + w..base + b].copy_from_slice(&wv);
            ac.params[base + b..base + b + dout].copy_from_slice(&bv);
        }
    }
    let lsv = st.get_f32("log_std", Some(&[cfg.action_dim]))?;
    ac.params[ls..co].copy_from_slice(&lsv);
    let nm: serde_json::Value = serde_json::from_str(st.meta("obs_norm")?)
        .map_err(|e| FileError::Corrupt(format!("obs_norm metadata: {e}")))?;
    let clip = nm["clip"]
        .as_f64()
        .ok_or_else(|| FileError::Corrupt("obs_norm.clip missing".into()))? as f32;
    let eps = nm["eps"]
        .as_f64()
        .ok_or_else(|| FileError::Corrupt("obs_norm.eps missing".into()))? as f32;
    let d = cfg.obs_dim;
    let mean = st.get_f64("obs_norm.mean", Some(&[d]))?;
    let var = st.get_f64("obs_norm.var", Some(&[d]))?;
    let count = st.get_f64("obs_norm.count", Some(&[1]))?[0];
    Ok((ac, RunningNorm::from_parts(mean, var, count, clip, eps)))
}

/// Saves a policy file atomically.
pub fn save_policy(
    path: &Path,
    ac: &ActorCritic<f32>,
    norm: &RunningNorm,
) -> Result<(), FileError> {
    policy_to_safetensors(ac, norm).write_atomic(path)
}

/// Loads a policy file (any valid network shape).
pub fn load_policy(path: &Path) -> Result<(ActorCritic<f32>, RunningNorm), FileError> {
    let st = SafeTensors::read(path)?;
    policy_from_safetensors(&st, None).map_err(|e| e.at(path))
}
