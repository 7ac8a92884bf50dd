"""The faces: the command line, plots and figure files, notebook parameters, the reproduce driver, the README writer and the bench."""
