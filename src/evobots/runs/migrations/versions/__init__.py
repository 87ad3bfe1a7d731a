"""The results database's schema revisions, oldest first (0001: the first versioned one)."""
