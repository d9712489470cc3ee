; format_conversions: %x, %o and %c, zero padding and widths on them; the flags CLIPS refuses
; (+, space, #) are an error that stops the command
(printout t (format nil "%5.2f|%-6d|%e|%g|%x|%o|%%|%s" 3.14159 42 12345.678 0.0001234 255 8 "hi") crlf)
(printout t (format nil "%10s|%-10s|%c" abc "def" 65) crlf)
(printout t (format nil "%#x|%#o|%08x|%-5x|%.4x|%x|%o" 255 8 255 10 7 -1 -1) crlf)
(printout t (format nil "%c%c%c|%5c|%-3c|" 72 105 33 66 67) crlf)
(printout t (format nil "%c" abc) crlf)
(printout t (format nil "%+d|" 5) crlf)
(printout t (format nil "% d|" 5) crlf)
(printout t (format nil "%05d|%-5d|%08x|%-5x|%.4x|%x|%o" 42 42 255 10 7 -1 -1) crlf)
(printout t (format nil "%#g" 1.5) crlf)
(exit)
