# model: filled in by its component
