//! Object assets: procedural YCB-like meshes, their collision parts, and the object catalogue.
