# prior: filled in by its component
