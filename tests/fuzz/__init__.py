"""Fuzzing the reader: an atheris target and a bounded hypothesis test over mutated real bytes."""
