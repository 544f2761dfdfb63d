//! toddler_tests: end-to-end tests that start the real binaries
