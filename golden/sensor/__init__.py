"""The whole sensor as the golden models see it: the input guard's repair of malformed video and what every output frame must be."""
