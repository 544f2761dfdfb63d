//! toddler_sim
