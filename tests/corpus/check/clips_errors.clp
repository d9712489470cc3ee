;; Syntax errors in CLIPS files: each ends only its construct; the next line starting with `(`
;; is parsed again.
(defrule missing-paren
   (guest (name ?n)
   =>
   (printout t ?n crlf))

(deftemplate t1 (slot a) (feld b))

(defrule no-arrow (point ?x) (printout t ?x))

(defrule bad-elements (not) (exists) (test ?x) (forall (a)) => (halt))

(deftemplate big (slot n (default 99999999999999999999)))

(defclass POINT (is-a USER) (slot x))
(defmethod area ((?s POINT)))

(reset)
(run)

(defrule fine (point ?x) => (printout t ?x crlf))
(defrule unterminated => (printout t "no end
