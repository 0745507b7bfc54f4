"""The golden models (numpy): float references and the bit-exact integer models that are the hardware's contract, metrics, file formats and bundled data."""
