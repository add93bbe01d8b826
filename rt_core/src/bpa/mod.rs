//! Ball-Pivoting surface reconstruction (in progress).
