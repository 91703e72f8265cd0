echo todo; exit 1
