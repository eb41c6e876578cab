# cmake -DPAGE=src.scd -DPART=driver_options.scd.part -DOUT=page.scd -P fill_page.cmake
# Writes PAGE with @DRIVER_OPTIONS@ replaced by the text of PART (the driver table, generated).
file(READ ${PAGE} page)
file(READ ${PART} part)
string(STRIP "${part}" part)
string(REPLACE "@DRIVER_OPTIONS@" "${part}" page "${page}")
file(WRITE ${OUT} "${page}")
