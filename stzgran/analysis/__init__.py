"""Analysis of computed results: features of steady profiles (:mod:`.features`)."""
