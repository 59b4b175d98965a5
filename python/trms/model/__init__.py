"""The model: variables from modelDescription.xml, generated code, the effect catalog, the NumPy reference, geometry and test scenarios."""
