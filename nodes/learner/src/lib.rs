//! toddler_learner
