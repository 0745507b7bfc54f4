"""File formats and data: .flo flow files, image sequences and video, the Middlebury flow colours, the bundled sequences."""
