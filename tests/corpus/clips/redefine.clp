; loaded twice by redefine.bat
(defrule show (item ?n) => (printout t "item " ?n crlf))
