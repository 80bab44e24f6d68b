# formats/: the weights format (SPEC.md). The reader is freestanding; the writer is host-only.
