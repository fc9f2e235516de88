"""The HARPS terminal front end: the command line, and (from step 5) the Textual operator console."""
