//! Nothing but the multi-process tests in `tests/`.
