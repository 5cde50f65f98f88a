"""Input and output: data tables (:mod:`.tables`) and a command's results (:mod:`.output`)."""
