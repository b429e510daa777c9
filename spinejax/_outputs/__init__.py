"""What a solve returns: the Response (its channels, units and validity) and the span-wise
stress maxima."""
