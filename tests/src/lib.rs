//! End-to-end tests of peri live in `tests/`; this library is empty.
