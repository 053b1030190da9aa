"""Pure functions over image arrays: the paper's feature extraction and its robust twin."""
