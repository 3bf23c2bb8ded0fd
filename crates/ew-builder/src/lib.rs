//! Per-operator Ergonomic Workspace: parallel arm sweep, exact RULA-1 membership, watertight mesh, fidelity.
