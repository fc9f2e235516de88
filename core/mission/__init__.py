"""The mission loop (paper Algorithm 2) in parts, the events it emits, the MCAP recorder, whole
trials and the end-of-trial questionnaires."""
