"""FE side of flexsid: element families (frame1d, plane2d, imported meshes), supports, eigen
solves, static load cases and the model files that name them (README: the parts)."""
