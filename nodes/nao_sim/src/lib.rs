//! toddler_nao_sim
