"""Processor-side software of the heliovision sensor and its command line."""
