"""The HARPS terminal front end: the command line, the Textual operator console, scripted trials and replay."""
