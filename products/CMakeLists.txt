# photongate_products: georeferencing, LAS I/O, PCL filters, GDAL DEMs, accuracy (issue 5).
# Not built yet: nothing here until the products stage lands.
