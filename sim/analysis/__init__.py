"""What the figures come from: the evaluated cases and their sweeps (:mod:`.cases`), the
evaluation report (:mod:`.evaluate`, ``trinocular evaluate``), the gap tracker's model
(:mod:`.track`) and the pictures and plots (:mod:`.pictures`)."""
