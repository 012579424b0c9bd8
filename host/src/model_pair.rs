//! A model as an evaluation runs it: its int8 blob and, optionally, the `f32` weights it was
//! quantised from, both living for the whole process (the estimators borrow them). The
//! paper's network ([`crate::net::NetModel`]) and the learned estimator's
//! ([`crate::learned::LearnedModel`]) are two of these.

/// An int8 blob and its optional `f32` source.
pub struct ModelPair<F: 'static> {
    /// The model blob.
    pub blob: &'static [u8],
    /// The `f32` weights, for the `(f32)` row.
    pub float: Option<&'static F>,
}

impl<F> ModelPair<F> {
    /// Keeps `blob` and `float` for the life of the process.
    pub fn leak(blob: Vec<u8>, float: Option<F>) -> Self {
        Self {
            blob: Box::leak(blob.into_boxed_slice()),
            float: float.map(|f| &*Box::leak(Box::new(f))),
        }
    }
}

impl<F> Clone for ModelPair<F> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<F> Copy for ModelPair<F> {}

impl<F> PartialEq for ModelPair<F> {
    /// The same model: the same bytes in the same place.
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self.blob, other.blob)
            && match (self.float, other.float) {
                (Some(a), Some(b)) => std::ptr::eq(a, b),
                (None, None) => true,
                _ => false,
            }
    }
}

impl<F> std::fmt::Debug for ModelPair<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelPair")
            .field("blob_bytes", &self.blob.len())
            .field("float", &self.float.is_some())
            .finish()
    }
}

/// The model blob parsers' contract (the paper network's `Model`, the learned estimator's
/// `Mlp`): an error is the one the bytes call for (where that is cheap to
/// tell: magic, version, checksum), and an accepted blob gives a network that checks, and the
/// same model when parsed again.
///
/// Shared by the `model_blob` fuzz target and `host/tests/random_input.rs`.
pub fn check_blob_contract(b: &[u8]) -> Result<(), String> {
    use mdrone_core::nn::blob::{self, BlobError, Model};
    use mdrone_core::nn::mlp::Mlp;
    let crc_ok = || {
        let h = u16::from_le_bytes([b[6], b[7]]) as usize;
        let p = u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize;
        let crc = u32::from_le_bytes([b[12], b[13], b[14], b[15]]);
        b.get(16..16 + h + p).map(|body| blob::crc32(body) == crc)
    };
    match Model::parse(b) {
        Err(e) => {
            let ok = match e {
                // Shorter than the preamble states, or than the shapes need.
                BlobError::Truncated => b.len() < 16 || crc_ok() != Some(false),
                BlobError::Magic => b[..4] != blob::MAGIC,
                BlobError::Version(v) => b[..4] == blob::MAGIC && v != blob::VERSION,
                BlobError::Checksum => crc_ok() == Some(false),
                BlobError::Header | BlobError::Shape | BlobError::TooLarge => {
                    crc_ok() == Some(true)
                }
            };
            if !ok || e.to_string().is_empty() {
                return Err(format!("unclear blob error {e:?}"));
            }
        }
        Ok(m) => {
            let net = m
                .net()
                .map_err(|e| format!("accepted, but net() fails: {e}"))?;
            net.check()
                .map_err(|e| format!("accepted, but the net does not check: {e:?}"))?;
            let again = Model::parse(b).map_err(|e| format!("second parse: {e}"))?;
            if again.header != m.header {
                return Err("a second parse differs".into());
            }
        }
    }
    match Mlp::parse(b) {
        Err(e) if e.to_string().is_empty() => Err(format!("unclear mlp error {e:?}")),
        Err(_) => Ok(()),
        Ok(m) => {
            if m.layers() == 0 || m.inputs() == 0 || m.outputs() == 0 {
                return Err("accepted an mlp without layers".into());
            }
            Ok(())
        }
    }
}
