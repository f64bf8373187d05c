"""The inputs stage: roster files and image manifests, read and validated into plain data."""
