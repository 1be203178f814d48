"""The reference of the model-file keys, generated from the schema (:mod:`.schema`)."""
def reference_markdown() -> str:
    return ""
