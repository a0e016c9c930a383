"""Output: files are written under a temporary name and renamed, so they are whole or absent."""
