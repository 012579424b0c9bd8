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
