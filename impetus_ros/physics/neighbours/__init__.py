"""Finding each particle's neighbours: the bucket grid and the Verlet list built from it (the
production path, with the state kept in cell order), and the seed's fixed slots grid."""
