//! toddler_supervisor
