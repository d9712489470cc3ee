; and / or CEs: or splits a rule into alternatives (one activation per satisfied branch)
(defrule emergency
   (or (fire ?where) (flood ?where) (and (smoke ?where) (heat ?where)))
   =>
   (printout t "emergency in " ?where crlf))
(defrule both
   (and (a ?x) (b ?x))
   =>
   (printout t "a and b on " ?x crlf))
(defrule nested
   (item ?i)
   (or (and (color ?i red) (size ?i big))
       (not (color ?i ?)))
   =>
   (printout t "item " ?i " is big red or uncolored" crlf))
(reset)
(assert (fire kitchen) (flood cellar) (smoke attic) (heat attic) (smoke garage) (fire cellar))
(assert (a 1) (b 1) (a 2) (b 3))
(assert (item p) (item q) (item r) (color p red) (size p big) (color q blue))
(run)
(exit)
