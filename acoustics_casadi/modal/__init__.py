"""modal."""
