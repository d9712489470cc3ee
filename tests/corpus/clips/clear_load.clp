; loaded by clear_load.bat
(deftemplate reading (slot v))
(deffacts readings (reading (v 3)) (reading (v 8)))
(defglobal ?*limit* = 5)
(deffunction over (?x) (> ?x ?*limit*))
(defrule high
   (reading (v ?v&:(over ?v)))
   =>
   (printout t "high reading " ?v crlf))
(defrule low
   (reading (v ?v&:(not (over ?v))))
   (not (reading (v ?w&:(< ?w ?v))))
   =>
   (printout t "lowest reading " ?v crlf))
