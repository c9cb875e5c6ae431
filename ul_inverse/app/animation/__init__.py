"""What ``ul-inverse animate`` (``ul_inverse.app.animate``) is made of: ``run`` (the bag
read back as arrays), ``scene`` (the frames and what each shows), ``painter`` (parts as
matplotlib artists) and ``figure`` (the panels, frame by frame, and the GIF/MP4 writers).
"""
