"""The hardware (Amaranth 0.5): stream blocks, arithmetic, the two flow pipelines, the obstacle pipeline, the AXI4 memory system and the sensor top."""
