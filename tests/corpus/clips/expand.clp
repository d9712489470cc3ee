;; expand: recursion over a wildcard parameter with expand$, switch, return from a while, a
;; not of an and, exists, auto-focus, multifield wildcards around two fields
(defglobal ?*threshold* = 5)
(deffunction sum$ (?first $?rest) (if (= (length$ ?rest) 0) then ?first else (+ ?first (sum$ (expand$ ?rest)))))
(deffunction classify (?n)
  (switch (mod ?n 3)
    (case 0 then fizz)
    (case 1 then (if (> ?n ?*threshold*) then big else small))
    (default other)))
(deffunction find-first (?x $?items)
  (bind ?i 1)
  (while (<= ?i (length$ ?items)) do
    (if (eq (nth$ ?i ?items) ?x) then (return ?i))
    (bind ?i (+ ?i 1)))
  0)
(defrule pairs
  (list $? ?a ?b&:(> ?b ?a) $?)
  =>
  (printout t "rise " ?a " -> " ?b crlf))
(defrule no-big
  (not (and (list $? ?x $?) (test (> ?x ?*threshold*))))
  =>
  (printout t "nothing above threshold" crlf))
(defrule some-even
  (exists (list $? ?e&:(evenp ?e) $?) (flag on))
  =>
  (printout t "an even number with the flag" crlf))
(defrule urgent
  (declare (auto-focus TRUE) (salience 20))
  (alarm ?level&~low)
  =>
  (printout t "alarm " ?level crlf))
(defrule summary
  (declare (salience -10))
  (list $?all)
  =>
  (printout t "sum " (sum$ (expand$ ?all)) " classes " (classify 3) " " (classify 7) " " (classify 4) " " (classify 5)
     " pos " (find-first 4 (expand$ ?all)) " " (find-first 99 ?all) crlf))
