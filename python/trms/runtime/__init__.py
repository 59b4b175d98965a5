"""Running the model: building the FMU and the core library, the cffi core, fmpy runs, augmented FMUs."""
