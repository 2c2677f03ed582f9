"""The published model contract every stage reads (ImplicitModel), its invariants and units."""
