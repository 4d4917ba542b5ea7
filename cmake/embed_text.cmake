# Writes the text file IN into OUT as one C++ raw string literal (for #include inside an
# initializer). Run by a custom command: cmake -DIN=... -DOUT=... -P embed_text.cmake
file(READ "${IN}" content)
string(FIND "${content}" ")PROPRIO_EMBED\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${IN} contains the raw string delimiter )PROPRIO_EMBED\"")
endif()
file(WRITE "${OUT}" "R\"PROPRIO_EMBED(${content})PROPRIO_EMBED\"\n")
