"""Developer and verification tools: golden vectors for firmware teams, benchmarks."""
