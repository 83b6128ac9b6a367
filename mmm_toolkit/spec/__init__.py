"""The model-file spec: pydantic models, the line-keeping loader and named variants."""
